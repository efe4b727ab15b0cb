"""Frames/s of Simulator.step+observe vs bare p.getCameraImage, and collision-check cost.

Run: PYTHONPATH=. python benchmarks/bench_sim.py [--seed 4] [--frames 60]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time

import numpy as np
import pybullet as p

from oval_ros.actions import Action
from sim_bridge.simulator import SimConfig, Simulator
from sim_bridge.world_generator import generate_world


def _machine() -> str:
    return (f"{platform.processor() or platform.machine()} | {' '.join(platform.uname()[:3])}"
            f" | {os.cpu_count()} CPUs | Python {sys.version.split()[0]}")


def _start(sim: Simulator) -> None:
    for room in sim.world.rooms:
        if room.floor == 0 and not sim.collision_check(*room.center, 0):
            sim.reset(*room.center, 0.0, 0)
            return
    raise RuntimeError("no free room centre")


def bench(seed: int, width: int, height: int, frames: int) -> None:
    world = generate_world(seed)
    sim = Simulator(world, SimConfig(width=width, height=height))
    _start(sim)
    rng = np.random.default_rng(0)
    actions = rng.choice([Action.MOVE_FORWARD, Action.TURN_LEFT, Action.TURN_RIGHT], frames)
    poses, sim_t = [], []
    for a in actions:
        t0 = time.perf_counter()
        sim.step(a)
        sim.observe()
        sim_t.append(time.perf_counter() - t0)
        poses.append(sim.camera_matrices())
    bare_t = []
    for view, proj in poses:
        t0 = time.perf_counter()
        p.getCameraImage(width, height, view, proj, shadow=0, renderer=p.ER_TINY_RENDERER,
                         physicsClientId=sim.scene.client)
        bare_t.append(time.perf_counter() - t0)
    ms_sim, ms_bare = statistics.median(sim_t) * 1e3, statistics.median(bare_t) * 1e3
    print(f"{width}x{height}: step+observe {ms_sim:6.1f} ms ({1e3 / ms_sim:5.1f} fps)  "
          f"bare getCameraImage {ms_bare:6.1f} ms ({1e3 / ms_bare:5.1f} fps)  "
          f"ratio {ms_bare / ms_sim:.1%}  [{len(world.objects)} objects, "
          f"{len(world.rooms)} rooms, {len(world.floors)} floor(s)]")
    x0, y0, x1, y1 = world.floor_bounds(0)
    pts = rng.uniform((x0, y0), (x1, y1), size=(2000, 2))
    t0 = time.perf_counter()
    for x, y in pts:
        sim.collision_check(float(x), float(y), 0)
    print(f"  collision_check: {(time.perf_counter() - t0) / len(pts) * 1e6:.1f} us per call")
    sim.close()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=4)
    ap.add_argument("--frames", type=int, default=60)
    args = ap.parse_args()
    print("machine:", _machine())
    for w, h in ((320, 240), (640, 480)):
        bench(args.seed, w, h, args.frames)


if __name__ == "__main__":
    main()
