"""Memory growth over a long lifelong run: entries, RAM and SQLite size against objects seen.

Twenty goals one after another in one world (in-process harness, SQLite memory, evaluator
ground truth for the objects seen), once with the default instance association and once
with the paper's same-label association. Per goal it prints frames so far, entries, seen
objects (>= 200 px at 320x240), entries per seen object, the bytes the entries hold in RAM
(crops, histograms and scene views: what grows with the memory) and the database size.

Run from the repository root: ``PYTHONPATH=. python benchmarks/bench_memory_growth.py``
(``--goals N``, ``--resolution WxH``, ``--world-seed S``, ``--max-steps N``).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

from oval_ros.benchmark.episode import BenchSystem, RunSettings
from oval_ros.memory.matching import AssociationMode
from oval_ros.memory.store import MemoryStore
from sim_bridge.session import default_start
from sim_bridge.world_generator import generate_world


def machine() -> str:
    u = platform.uname()
    return (f"{u.system} {u.release} {u.machine}, {os.cpu_count()} CPUs, "
            f"Python {sys.version.split()[0]}")


def goal_sequence(world_seed: int, count: int) -> list[str]:
    """``count`` goals cycling over the categories present on floor 0, sorted by name."""
    world = generate_world(world_seed)
    categories = sorted({o.category for o in world.objects if o.floor == 0})
    return [categories[(7 * k) % len(categories)] for k in range(count)]


def run(mode: AssociationMode, goals: list[str], args: argparse.Namespace) -> None:
    world = generate_world(args.world_seed)
    w, h = args.resolution
    base = RunSettings(width=w, height=h, max_steps=args.max_steps).base_config()
    memory = dataclasses.replace(base.system.memory, association=dataclasses.replace(
        base.system.memory.association, mode=mode))
    config = dataclasses.replace(base, system=dataclasses.replace(base.system, memory=memory))
    print(f"\nassociation {mode.value}:")
    print("  goal  frames  entries  seen  per-seen  RAM (MiB)  DB (MiB)  success")
    with tempfile.TemporaryDirectory() as tmp, BenchSystem(world, config, 0) as system:
        db = Path(tmp) / "memory.sqlite"
        system.memory.close()
        system.memory = MemoryStore(memory, db_path=db)
        system.view.memory = system.memory
        system.lifelong = type(system.lifelong)(config.system.lifelong, [
            system.omap.clear, system.memory.clear_scene])
        frames = 0
        for k, goal in enumerate(goals):
            start = default_start(world, 0, args.world_seed) if k == 0 else None
            result = system.run_episode(goal, "growth", start, 0)
            frames += result.steps + 1
            q = system.memory_quality()
            ram = sum(sum(c.nbytes for c in e.crops) + e.histogram.nbytes
                      + sum(v.nbytes for v in e.views)
                      for e in system.memory.entries()) / 2**20
            size = sum(p.stat().st_size for p in Path(tmp).glob("memory.sqlite*")) / 2**20
            print(f"  {k + 1:4d}  {frames:6d}  {q.entries:7d}  {q.seen_objects:4d}  "
                  f"{q.entries_per_seen_object:8.2f}  {ram:9.1f}  {size:8.2f}  "
                  f"{'yes' if result.success else 'no'}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--goals", type=int, default=20)
    parser.add_argument("--world-seed", type=int, default=4)
    parser.add_argument("--max-steps", type=int, default=500)
    parser.add_argument("--resolution", type=lambda t: tuple(int(v) for v in t.split("x")),
                        default=(320, 240))
    args = parser.parse_args()
    goals = goal_sequence(args.world_seed, args.goals)
    print("machine:", machine())
    print(f"world {args.world_seed}, {args.resolution[0]}x{args.resolution[1]}, goals: "
          f"{', '.join(goals)}")
    t0 = time.monotonic()
    for mode in (AssociationMode.INSTANCE, AssociationMode.PAPER):
        run(mode, goals, args)
    print(f"\nwall {time.monotonic() - t0:.0f} s")


if __name__ == "__main__":
    main()
