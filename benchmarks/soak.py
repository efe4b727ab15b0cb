"""Soak: lifelong goals on the mission's graph for ``--minutes``, worlds in turn; every
node's RSS and the memory database's size sampled (see :mod:`oval_testing.soak`).

Prints the goals as they end, then per node the RSS at ``--warmup`` minutes and at the end,
the database size, the simulator's RSS after each reset and the machine. Targets: RSS
growth < 10 % after the warm-up for every node, the simulator's RSS after the last cycle of
resets through the worlds within 10 % of the first cycle after the warm-up.

Run: source scripts/env.sh && python benchmarks/soak.py [--minutes 60] [--warmup 10]
     [--seed 0] [--domain-id 49] [--out reports/soak]
Exit status 1 when a target is missed.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import asdict
from pathlib import Path

# oval_testing (test support, never installed) lives at the repository root.
sys.path.append(str(Path(__file__).resolve().parents[1]))

from flood import machine

from oval_testing.soak import growth, reset_growth, run_soak

WORLDS = (4, 5, 6)
LIMIT = 1.10


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--minutes", type=float, default=60.0, help="how long goals are sent")
    p.add_argument("--warmup", type=float, default=10.0, help="minutes before growth counts")
    p.add_argument("--period", type=float, default=30.0, help="seconds between samples")
    p.add_argument("--seed", type=int, default=0, help="goals, labeller and agent")
    p.add_argument("--domain-id", type=int, default=49,
                   help="private ROS_DOMAIN_ID (below the test suite's 61-101)")
    p.add_argument("--out", type=Path, default=Path("reports") / "soak")
    args = p.parse_args(argv)
    if args.minutes <= 0 or not 0 <= args.warmup < args.minutes:
        p.error("need --minutes > 0 and 0 <= --warmup < --minutes")
    print(f"machine: {machine()}", flush=True)
    work = args.out / time.strftime("%Y%m%d-%H%M%S")
    result = run_soak(work, args.minutes * 60.0, args.seed, args.domain_id, WORLDS,
                      period=args.period, say=lambda line: print(line, flush=True))
    (work / "samples.json").write_text(json.dumps(asdict(result), indent=1), encoding="utf-8")
    problems = [f"error: {result.error}"] if result.error else []
    print(f"goals {result.goals}, successes {result.successes}; samples in "
          f"{work / 'samples.json'}")
    for node, (first, last, ratio) in sorted(growth(result, args.warmup * 60.0).items()):
        print(f"{node:14s} RSS {first / 1024:7.1f} MiB at {args.warmup:g} min -> "
              f"{last / 1024:7.1f} MiB at the end ({100 * (ratio - 1):+.1f} %)")
        if ratio >= LIMIT:
            problems.append(f"{node} grew {100 * (ratio - 1):.1f} % after the warm-up")
    if result.samples:
        print(f"memory database {result.samples[0].db_bytes} -> "
              f"{result.samples[-1].db_bytes} bytes")
    print("simulator RSS after each reset (world, MiB): "
          + ", ".join(f"{w} {r / 1024:.0f}" for _, w, r in result.resets))
    per_reset = reset_growth(result, len(WORLDS), args.warmup * 60.0)
    if per_reset is None:
        problems.append("fewer than two cycles of resets after the warm-up: growth unknown")
    else:
        print(f"simulator RSS after the last cycle of resets / the first after the warm-up: "
              f"{per_reset:.3f}")
        if per_reset >= LIMIT:
            problems.append(f"the simulator grows per reset ({per_reset:.3f})")
    print("targets: " + ("all met" if not problems else "; ".join(problems)))
    print(f"machine at the end: {machine()}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
