"""Analytic depth rendering of vertical-wall scenes, for tests and benchmarks of the map.

A scene is a list of vertical wall rectangles standing on a floor plane; each pixel's ray
is intersected exactly with the floor and every wall (no ceiling: upward rays that miss
every wall give +inf, "no return").
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from oval_ros.geometry import CameraIntrinsics, camera_pose_matrix
from oval_ros.mapping.grid import FloatArray
from oval_ros.robot import DEFAULT_ROBOT


@dataclass(frozen=True)
class Wall:
    """A vertical wall from (x0, y0) to (x1, y1), ``height`` metres tall from the floor."""

    x0: float
    y0: float
    x1: float
    y1: float
    height: float = 2.5


def box_room(
    x_min: float, y_min: float, size: float, door_width: float, height: float = 2.5
) -> list[Wall]:
    """A square room [x_min, x_min + size]² with a doorway centred in its +x wall."""
    x_max, y_max = x_min + size, y_min + size
    y_mid = y_min + size / 2.0
    return [
        Wall(x_min, y_min, x_max, y_min, height),
        Wall(x_min, y_max, x_max, y_max, height),
        Wall(x_min, y_min, x_min, y_max, height),
        Wall(x_max, y_min, x_max, y_mid - door_width / 2.0, height),
        Wall(x_max, y_mid + door_width / 2.0, x_max, y_max, height),
    ]


def render_depth(
    walls: list[Wall],
    intrinsics: CameraIntrinsics,
    t_map_optical: FloatArray,
    floor_z: float = 0.0,
) -> NDArray[np.float32]:
    """Planar z-depth image (float32 metres, +inf where a ray hits nothing)."""
    v, u = np.mgrid[0 : intrinsics.height, 0 : intrinsics.width].astype(np.float64)
    d_opt = np.stack(
        [(u - intrinsics.cx) / intrinsics.fx, (v - intrinsics.cy) / intrinsics.fy,
         np.ones_like(u)], axis=-1,
    )
    # Ray point = origin + t * direction, with t equal to the optical-frame z (planar depth).
    direction = d_opt @ t_map_optical[:3, :3].T
    origin = t_map_optical[:3, 3]
    best = np.full(u.shape, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_floor = (floor_z - origin[2]) / direction[..., 2]
        best = np.where((direction[..., 2] < 0) & (t_floor > 0), t_floor, best)
        dx, dy, dz = direction[..., 0], direction[..., 1], direction[..., 2]
        for w in walls:
            ex, ey = w.x1 - w.x0, w.y1 - w.y0
            denom = dx * ey - dy * ex
            ox, oy = w.x0 - origin[0], w.y0 - origin[1]
            t = (ox * ey - oy * ex) / denom
            s = (ox * dy - oy * dx) / denom
            z = origin[2] + t * dz
            ok = (t > 0) & (s >= 0) & (s <= 1) & (z >= floor_z) & (z <= floor_z + w.height)
            best = np.where(ok & (t < best), t, best)
    return best.astype(np.float32)


def wall_cells(walls: list[Wall], resolution: float, anchor: tuple[float, float] = (0.0, 0.0)
               ) -> set[tuple[int, int]]:
    """Global cells (ix, iy) that the walls' footprints pass through."""
    cells: set[tuple[int, int]] = set()
    for w in walls:
        n = int(np.ceil(np.hypot(w.x1 - w.x0, w.y1 - w.y0) / (0.1 * resolution))) + 1
        s = np.linspace(0.0, 1.0, n)
        x = w.x0 + s * (w.x1 - w.x0)
        y = w.y0 + s * (w.y1 - w.y0)
        ix = np.floor((x - anchor[0]) / resolution).astype(np.int64)
        iy = np.floor((y - anchor[1]) / resolution).astype(np.int64)
        cells.update(zip(ix.tolist(), iy.tolist(), strict=True))
    return cells


def look_around(
    integrate: Callable[[NDArray[np.float32], CameraIntrinsics, FloatArray], None],
    walls: list[Wall],
    intrinsics: CameraIntrinsics,
    positions: list[tuple[float, float]],
    camera_height: float = DEFAULT_ROBOT.camera.height,
    n_yaw: int = 12,
) -> None:
    """Render and integrate a full turn of ``n_yaw`` views at each position."""
    for x, y in positions:
        for k in range(n_yaw):
            t = camera_pose_matrix(x, y, 2.0 * math.pi * k / n_yaw, camera_height, 0.0)
            integrate(render_depth(walls, intrinsics, t), intrinsics, t)
