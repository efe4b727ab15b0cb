"""Simulator memory across resets: RSS after each reset into a different (or cycled) world.

Resets the ROS-free simulator core (:class:`sim_bridge.session.SimSession`, what the
sim_bridge node's ``sim/reset`` calls) into ``--resets`` generated worlds, seeds
``--seed``, ``--seed + 1``, ... (``--cycle N`` cycles over the first N instead), renders one
frame after each and asks ``evaluation/evaluate_stop``'s ground truth of one category there.
Per reset it prints the process RSS, the worlds whose ground truth is cached, the connected
pybullet clients and the loaded client's bodies; ``--trace`` adds the Python allocation sites
(tracemalloc, numpy arrays included) holding the most memory at the end.

Run from the repository root: ``PYTHONPATH=. python benchmarks/bench_sim_resets.py``
(``--resets 70``, ``--cycle 3``, ``--resolution 320x240``, ``--trace``).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
import tracemalloc

import pybullet as p

from sim_bridge.ground_truth import cached_worlds
from sim_bridge.session import SimSession
from sim_bridge.simulator import SimConfig

# pybullet's client ids lie below its MAX_PHYSICS_CLIENTS.
_MAX_CLIENTS = 1024


def machine() -> str:
    """CPU model, kernel, cores and Python of this machine."""
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            model = next(line.split(":", 1)[1].strip() for line in f
                         if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    u = platform.uname()
    return (f"{model} | {u.system} {u.release} {u.machine} | {os.cpu_count()} CPUs | "
            f"Python {sys.version.split()[0]}")


def rss_mb() -> float:
    """Resident set size of this process (MiB) from /proc/self/statm."""
    with open("/proc/self/statm", encoding="utf-8") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def connected_clients() -> int:
    """pybullet physics clients this process holds open."""
    return sum(bool(p.isConnected(c)) for c in range(_MAX_CLIENTS))


def run(resets: int, seed: int, cycle: int, width: int, height: int, trace: bool) -> None:
    print(f"machine: {machine()}")
    print(f"{resets} resets, worlds {seed}..{seed + (cycle or resets) - 1}"
          f"{' cycled' if cycle else ' (all different)'}, {width}x{height}")
    if trace:
        tracemalloc.start(8)
    session = SimSession(SimConfig(width=width, height=height), 0.25)
    rss = []
    for i in range(resets):
        world_seed = seed + (i % cycle if cycle else i)
        t0 = time.perf_counter()
        session.reset_world(world_seed, 0, None)
        session.observe()
        session.evaluate_stop(session.world.objects[0].category)
        dt = time.perf_counter() - t0
        rss.append(rss_mb())
        sim = session.sim
        assert sim is not None
        print(f"reset {i + 1:3d} world {world_seed:5d} ({len(session.world.floors)} floor(s)): "
              f"RSS {rss[-1]:6.1f} MiB | ground truth of {len(cached_worlds())} world(s) | "
              f"{connected_clients()} pybullet client(s), "
              f"{p.getNumBodies(physicsClientId=sim.scene.client)} bodies | {dt:.2f} s",
              flush=True)
    # RSS moves with each world's size; a per-reset leak shows as a later half above the
    # earlier one after the first 10 resets.
    late = rss[10:] or rss
    half = (len(late) + 1) // 2
    print(f"RSS: first {rss[0]:.1f} MiB, max {max(rss):.1f}, last {rss[-1]:.1f} MiB; "
          f"max over resets {len(rss) - len(late) + 1}-{len(rss) - len(late) + half} "
          f"{max(late[:half]):.1f} MiB, over the rest {max(late[half:] or late):.1f} MiB")
    if trace:
        snapshot = tracemalloc.take_snapshot()
        print("largest Python allocation sites (tracemalloc):")
        for stat in snapshot.statistics("traceback")[:5]:
            print(f"  {stat.size / 2**20:7.1f} MiB in {stat.count} blocks")
            for line in stat.traceback.format()[-6:]:
                print(f"    {line}")
    if session.sim is not None:
        session.sim.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resets", type=int, default=70)
    parser.add_argument("--seed", type=int, default=1000, help="first world seed")
    parser.add_argument("--cycle", type=int, default=0,
                        help="cycle over this many worlds (0: every reset a new world)")
    parser.add_argument("--resolution", default="320x240", help="WxH of the rendered frame")
    parser.add_argument("--trace", action="store_true",
                        help="print tracemalloc's largest allocation sites at the end")
    args = parser.parse_args()
    width, height = (int(v) for v in args.resolution.lower().split("x"))
    if args.resets < 1 or args.cycle < 0:
        parser.error("need --resets >= 1 and --cycle >= 0")
    run(args.resets, args.seed, args.cycle, width, height, args.trace)


if __name__ == "__main__":
    main()
