"""Command line: ``python -m sim_bridge.cli topdown|info --seed N``."""

from __future__ import annotations

import argparse
from collections import Counter
from collections.abc import Sequence

from sim_bridge.topdown import render_topdown
from sim_bridge.world_generator import generate_world


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m sim_bridge.cli")
    sub = ap.add_subparsers(dest="command", required=True)
    for name in ("topdown", "info"):
        sp = sub.add_parser(name)
        sp.add_argument("--seed", type=int, required=True)
        sp.add_argument("--kind", choices=("hotel", "apartment"))
        sp.add_argument("--floors", type=int)
        if name == "topdown":
            sp.add_argument("--floor", type=int, default=0)
            sp.add_argument("--out", required=True, help="PNG file to write")
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    world = generate_world(args.seed, kind=args.kind, floors=args.floors)
    if args.command == "topdown":
        if args.floor not in [f.index for f in world.floors]:
            print(f"world {world.name} has floors {[f.index for f in world.floors]}")
            return 2
        render_topdown(world, args.floor).save(args.out)
        print(f"wrote {args.out}")
        return 0
    print(f"world {world.name}  kind {world.kind}  hash {world.content_hash()}")
    for f in world.floors:
        rooms = [r for r in world.rooms if r.floor == f.index]
        n_obj = sum(1 for o in world.objects if o.floor == f.index)
        print(f"floor {f.index} z={f.z:.2f} m: {len(rooms)} rooms, {n_obj} objects")
    print("room types:", dict(sorted(Counter(r.room_type for r in world.rooms).items())))
    print(f"{len(world.objects)} objects in {len(world.categories())} categories:")
    for cat, n in sorted(Counter(o.category for o in world.objects).items()):
        print(f"  {cat}: {n}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
