"""Per-frame cost of the mapping core vs a VLFM-style obstacle map, and grid memory.

Run: PYTHONPATH=. python benchmarks/bench_mapping.py   (pins itself to one core)

Frames are rendered analytically (oval_testing.synthetic) in a 20 x 20 m flat of
4 x 4 m rooms with 1 m doorways, along a tour of the rooms with full turns.
The baseline reimplements VLFM's published ObstacleMap approach (Yokoyama et al. 2024):
a fixed 1000 x 1000 grid at 20 px/m, every depth pixel back-projected at full
resolution, height-filtered obstacles, cv2.dilate of the whole grid each frame, and the
explored area drawn as a FOV cone with cv2.fillPoly each frame.
"""

from __future__ import annotations

import math
import os
import platform
import sys
import time
from pathlib import Path

import cv2
import numpy as np

# oval_testing (test support, never installed) lives at the repository root.
sys.path.append(str(Path(__file__).resolve().parents[1]))

from oval_ros.geometry import (
    CameraIntrinsics,
    backproject_depth,
    camera_pose_matrix,
    transform_points,
)
from oval_ros.mapping.frontiers import extract_frontiers
from oval_ros.mapping.obstacle_map import ObstacleMap, ObstacleMapConfig
from oval_ros.mapping.planner import plan_path
from oval_ros.robot import DEFAULT_ROBOT
from oval_testing.synthetic import Wall, box_room, render_depth, wall_cells


class VlfmObstacleMap:
    """Baseline: VLFM's obstacle map as published (fixed grid, full-res points, fillPoly)."""

    def __init__(self, size: int = 1000, px_per_m: float = 20.0,
                 radius: float = DEFAULT_ROBOT.radius):
        self.size, self.ppm = size, px_per_m
        self.obstacle = np.zeros((size, size), dtype=bool)
        self.explored = np.zeros((size, size), dtype=bool)
        k = round(radius * px_per_m) * 2 + 1
        self.kernel = np.ones((k, k), dtype=np.uint8)
        self.navigable = np.zeros((size, size), dtype=bool)

    def _px(self, xy: np.ndarray) -> np.ndarray:
        return (xy * self.ppm + self.size // 2).astype(np.int32)

    def integrate(self, depth: np.ndarray, k: CameraIntrinsics, t: np.ndarray) -> None:
        pts = transform_points(t, backproject_depth(depth, k, 0.5, 5.0, stride=1))
        keep = (pts[:, 2] >= 0.10) & (pts[:, 2] <= 1.5)
        px = self._px(pts[keep, :2])
        ok = (px >= 0).all(axis=1) & (px < self.size).all(axis=1)
        self.obstacle[px[ok, 1], px[ok, 0]] = True
        dil = cv2.dilate(self.obstacle.astype(np.uint8), self.kernel, iterations=1)
        self.navigable = dil == 0
        cam = t[:3, 3]
        yaw = math.atan2(t[1, 2], t[0, 2])  # optical z axis on the ground plane
        half = k.hfov / 2.0
        angles = np.linspace(yaw - half, yaw + half, 20)
        cone = np.vstack([cam[:2], cam[:2] + 5.0 * np.stack([np.cos(angles),
                                                              np.sin(angles)], axis=1)])
        fov = np.zeros((self.size, self.size), dtype=np.uint8)
        cv2.fillPoly(fov, [self._px(cone)], 1)
        self.explored |= fov.astype(bool) & self.navigable


def flat_walls() -> list[Wall]:
    """5 x 5 rooms of 4 x 4 m, each with a 1 m doorway in its +x wall."""
    walls: list[Wall] = []
    for i in range(5):
        for j in range(5):
            walls += box_room(-9.975 + 4 * i, -9.975 + 4 * j, 4.0, 1.0)
    return walls


def frames(
    k: CameraIntrinsics, walls: list[Wall], n: int
) -> list[tuple[np.ndarray, np.ndarray]]:
    out = []
    for idx in range(n):
        x = -8.0 + (idx // 12) % 5 * 4.0
        y = -8.0 + (idx // 60) % 5 * 4.0
        t = camera_pose_matrix(x, y, 2.0 * math.pi * (idx % 12) / 12,
                               DEFAULT_ROBOT.camera.height, 0.0)
        out.append((render_depth(walls, k, t), t))
    return out


def median_ms(fn, items) -> float:  # type: ignore[no-untyped-def]
    ts = []
    for it in items:
        t0 = time.perf_counter()
        fn(it)
        ts.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(ts))


def obstacle_precision(m: ObstacleMap, walls: list[Wall]) -> tuple[float, float, int]:
    """Share of the map's obstacle cells that a wall's footprint passes through (exactly,
    and within one cell), and the number of obstacle cells."""
    truth = wall_cells(walls, m.resolution, m.grid.anchor)
    rows, cols = np.nonzero(m.obstacle)
    cells = m.grid.index_to_cell(rows, cols).tolist()
    exact = sum((ix, iy) in truth for ix, iy in cells)
    near = sum(any((ix + a, iy + b) in truth for a in (-1, 0, 1) for b in (-1, 0, 1))
               for ix, iy in cells)
    n = max(len(cells), 1)
    return exact / n, near / n, len(cells)


def bench_resolution(w: int, h: int, walls: list[Wall]) -> None:
    """Print per-frame figures of both maps at one image size."""
    k = CameraIntrinsics.from_hfov(w, h, DEFAULT_ROBOT.sensor.hfov)
    fr = frames(k, walls, 120)
    for stride in (1, 2):  # 2 is the default; 1 uses every pixel
        m = ObstacleMap(ObstacleMapConfig(pixel_stride=stride))
        t_map = median_ms(lambda f, m=m: m.integrate(f[0], k, f[1]), fr)
        exact, near, n_cells = obstacle_precision(m, walls)
        print(f"{w}x{h} stride {stride}: ours map {t_map:.2f} ms; obstacle precision "
              f"{exact:.4f} exact cell, {near:.4f} within one cell ({n_cells} cells)")
    robot = (float(fr[-1][1][0, 3]), float(fr[-1][1][1, 3]))

    def frontiers_fresh(_: int) -> None:
        m.version += 1  # defeat the inflation cache, as after a new frame
        extract_frontiers(m, robot)

    t_front = median_ms(frontiers_fresh, range(20))
    fronts = extract_frontiers(m, robot)
    goal = fronts[0].position if fronts else robot
    t_plan = median_ms(lambda _: plan_path(m, (-8.0, -8.0), goal), range(5))
    v = VlfmObstacleMap()
    t_vlfm = median_ms(lambda f: v.integrate(f[0], k, f[1]), fr)
    print(f"{w}x{h} stride 2: frontiers {t_front:.2f} ms "
          f"({len(fronts)} frontiers); plan across the explored flat {t_plan:.1f} ms "
          f"(grid {m.grid.shape}); VLFM-style map {t_vlfm:.2f} ms")


def main() -> None:
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    cv2.setNumThreads(1)
    uname = " ".join(platform.uname())
    print(f"machine: {platform.processor() or platform.machine()} | {uname}")
    print(f"cpus: {os.cpu_count()} (pinned to 1) | python {sys.version.split()[0]}")
    walls = flat_walls()
    for w, h in ((320, 240), (640, 480)):
        bench_resolution(w, h, walls)
    world = box_room(-9.975, -9.975, 20.0, 1.0)
    k = CameraIntrinsics.from_hfov(320, 240, DEFAULT_ROBOT.sensor.hfov)
    m = ObstacleMap()
    for f in frames(k, world, 300):
        m.integrate(f[0], k, f[1])
    v = VlfmObstacleMap()
    vlfm_bytes = v.obstacle.nbytes + v.explored.nbytes + v.navigable.nbytes
    print(f"memory 20x20 m world: ours {m.grid.nbytes / 1e6:.2f} MB, grid {m.grid.shape}; "
          f"VLFM-style fixed grid {vlfm_bytes / 1e6:.2f} MB")


if __name__ == "__main__":
    main()
