"""The optimised obstacle map against a plain reference of the same rules, cell for cell.

The reference back-projects every pixel to a 3-D world point, works on a fixed grid with
per-point unique/add.at bookkeeping and casts one azimuth bin at a time: no ray tables,
no per-frame window, no bincount codes, no depth-independent azimuth.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy import ndimage

from oval_ros.geometry import (
    CameraIntrinsics,
    backproject_depth,
    backproject_pixels,
    make_transform,
    rot_y,
    rot_z,
    transform_points,
)
from oval_ros.mapping.obstacle_map import ObstacleMap, ObstacleMapConfig
from oval_testing.synthetic import Wall, box_room, render_depth

K = CameraIntrinsics.from_hfov(160, 120, math.radians(79.0))
# A low box (obstacle band) and a kerb below it (neither obstacle nor floor).
ROOM = [*box_room(-2.0, -2.0, 4.0, 1.0), Wall(0.6, -0.4, 0.9, -0.4, 0.5),
        Wall(-0.7, 0.8, -0.7, 1.2, 0.05)]
PILLAR = [Wall(0.3, 0.2, 0.45, 0.25, 1.2)]
SIDE = 1000  # the reference's fixed grid: 50 m at 5 cm around the anchor
R_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


class ReferenceMap:
    """The obstacle map's rules, written plainly on a fixed grid of global cells."""

    def __init__(self, config: ObstacleMapConfig) -> None:
        self.cfg = config
        self.lo = -SIDE // 2  # global cell of array index 0 on both axes
        self.obstacle = np.zeros((SIDE, SIDE), bool)
        self.explored = np.zeros((SIDE, SIDE), bool)
        self.free_hits = np.zeros((SIDE, SIDE), np.int64)

    def cell(self, xy: NDArray[np.float64]) -> NDArray[np.int64]:
        return np.floor(xy / self.cfg.resolution).astype(np.int64) - self.lo

    def integrate(self, depth: NDArray[np.float32], k: CameraIntrinsics,
                  t: NDArray[np.float64], floor_z: float) -> None:
        cfg, s = self.cfg, self.cfg.pixel_stride
        d = depth[::s, ::s].astype(np.float64)
        rows, cols = np.mgrid[0 : d.shape[0], 0 : d.shape[1]]
        finite = np.isfinite(d)
        ret = finite & (d >= cfg.min_depth) & (d <= cfg.max_depth)
        far = np.isposinf(d) | (finite & (d > cfg.max_depth))
        use = ret | far
        z = np.where(ret, d, cfg.max_depth)[use]
        pts = transform_points(t, backproject_pixels(cols[use] * s * 1.0,
                                                     rows[use] * s * 1.0, z, k))
        height = pts[:, 2] - floor_z
        is_ret = ret[use]
        hit = is_ret & (height >= cfg.obstacle_min_height) & (
            height <= cfg.obstacle_max_height)
        floor = is_ret & (np.abs(height) <= cfg.floor_tolerance)
        c = self.cell(pts[:, :2])
        hit_now = np.zeros_like(self.obstacle)
        hit_now[c[hit, 1], c[hit, 0]] = True
        floor_n = np.zeros(self.obstacle.shape, np.int64)
        np.add.at(floor_n, (c[floor, 1], c[floor, 0]), 1)
        sel = self.obstacle & ~hit_now & (floor_n > 0)
        self.free_hits[sel] = np.minimum(self.free_hits[sel] + floor_n[sel], 65535)
        cleared = sel & (self.free_hits >= cfg.clear_free_hits)
        self.obstacle[cleared] = False
        self.free_hits[cleared] = 0
        self.obstacle[hit_now] = True
        self.free_hits[hit_now] = 0
        self.raycast(t[:2, 3], pts[:, :2], s / k.fx)
        self.explored[hit_now | (floor_n > 0)] = True
        seen = np.vstack([t[None, :2, 3], pts[:, :2]])
        self.absorb(self.cell(seen.min(axis=0) - 0.5), self.cell(seen.max(axis=0) + 0.5))

    def raycast(self, cam: NDArray[np.float64], ends: NDArray[np.float64],
                bin_width: float) -> None:
        res = self.cfg.resolution
        n_bins = math.ceil(2.0 * math.pi / bin_width)
        rel = ends - cam
        b = np.floor((np.arctan2(rel[:, 1], rel[:, 0]) + math.pi) * n_bins / (2 * math.pi))
        b = b.astype(np.int64) % n_bins  # atan2 = +pi is bin 0
        ranges = np.zeros(n_bins)
        np.maximum.at(ranges, b, np.hypot(rel[:, 0], rel[:, 1]))
        if not ranges.any():
            return
        step = 0.5 * res
        s = (np.arange(math.ceil(ranges.max() / step)) + 0.5) * step
        for k in np.nonzero(ranges)[0]:
            theta = (k + 0.5) * (2.0 * math.pi / n_bins) - math.pi
            along = s[s <= ranges[k]]
            xy = cam + along[:, None] * np.array([math.cos(theta), math.sin(theta)])
            c = self.cell(xy)
            for (ix, iy), dist in zip(c.tolist(), along.tolist(), strict=True):
                self.explored[iy, ix] = True
                if self.obstacle[iy, ix] and dist > self.cfg.robot_radius:
                    break

    def absorb(self, lo: NDArray[np.int64], hi: NDArray[np.int64]) -> None:
        window = self.explored[lo[1] : hi[1] + 1, lo[0] : hi[0] + 1]
        labels, n = ndimage.label(~window)
        edge = set(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
        max_cells = self.cfg.speck_max_area / self.cfg.resolution**2
        for lab in range(1, n + 1):
            blob = labels == lab
            if lab not in edge and blob.sum() <= max_cells:
                window[blob] = True


def pose(x: float, y: float, yaw: float, height: float, pitch: float, roll: float
         ) -> NDArray[np.float64]:
    """T_map_optical of a camera that may pitch and roll (a general rotation)."""
    roll_m = np.array([[1.0, 0.0, 0.0], [0.0, math.cos(roll), -math.sin(roll)],
                       [0.0, math.sin(roll), math.cos(roll)]])
    return make_transform(rot_z(yaw) @ rot_y(-pitch) @ roll_m @ R_OPTICAL,
                          np.array([x, y, height]))


def corrupt(depth: NDArray[np.float32], rng: np.random.Generator) -> NDArray[np.float32]:
    """Sprinkle the failure modes of a real sensor: NaN, 0, -inf, too near, too far."""
    out = depth.copy()
    bad = rng.random(out.shape)
    out[bad < 0.02] = np.nan
    out[(bad >= 0.02) & (bad < 0.03)] = 0.0
    out[(bad >= 0.03) & (bad < 0.035)] = -np.inf
    out[(bad >= 0.035) & (bad < 0.045)] = 0.2
    out[(bad >= 0.045) & (bad < 0.05)] = 7.5
    return out


def _frames(floor_z: float) -> list[tuple[NDArray[np.float32], NDArray[np.float64]]]:
    rng = np.random.default_rng(3)
    out = []
    for i in range(14):
        x, y = rng.uniform(-1.2, 1.2, 2)
        pitch = rng.uniform(-0.35, 0.2) if i % 2 else 0.0
        roll = rng.uniform(-0.2, 0.2) if i % 3 == 0 else 0.0
        t = pose(x, y, 2.0 * math.pi * i / 7, floor_z + 0.88, pitch, roll)
        # The pillar stands for the first half, then is gone: remembered obstacles clear.
        walls = ROOM + PILLAR if i < 7 else ROOM
        out.append((corrupt(render_depth(walls, K, t, floor_z), rng), t))
    return out


@pytest.mark.parametrize("stride", [1, 2])
@pytest.mark.parametrize("floor_z", [0.0, 0.37])
def test_optimised_map_equals_the_reference_cell_for_cell(stride: int, floor_z: float
                                                          ) -> None:
    cfg = ObstacleMapConfig(pixel_stride=stride, clear_free_hits=5)
    ours, ref = ObstacleMap(cfg), ReferenceMap(cfg)
    cleared_some = False
    for depth, t in _frames(floor_z):
        ours.integrate(depth, K, t, floor_z)
        ref.integrate(depth, K, t, floor_z)
        oy, ox = ours.grid.offset[1] - ref.lo, ours.grid.offset[0] - ref.lo
        h, w = ours.grid.shape
        for layer in ("obstacle", "explored"):
            mine = getattr(ours, layer)
            theirs = getattr(ref, layer)
            assert theirs.sum() == theirs[oy : oy + h, ox : ox + w].sum()  # nothing outside
            np.testing.assert_array_equal(mine, theirs[oy : oy + h, ox : ox + w], layer)
        np.testing.assert_array_equal(ours.grid.layers["free_hits"],
                                      ref.free_hits[oy : oy + h, ox : ox + w])
        cleared_some |= bool(ref.free_hits.any())
    assert cleared_some and ref.obstacle.sum() > 100 and ref.explored.sum() > 1000


def test_backproject_depth_keeps_exactly_the_valid_pixels() -> None:
    rng = np.random.default_rng(0)
    depth = corrupt(rng.uniform(0.3, 6.0, (K.height, K.width)).astype(np.float32), rng)
    depth[0, 0:8:2] = [np.float32(0.5), np.nextafter(np.float32(0.5), np.float32(0)),
                    np.float32(5.0), np.inf]
    pts = backproject_depth(depth, K, 0.5, 5.0, stride=2)
    d = depth[::2, ::2].astype(np.float64)
    rows, cols = np.nonzero(np.isfinite(d) & (d >= 0.5) & (d <= 5.0))
    want = backproject_pixels((cols * 2).astype(np.float64), (rows * 2).astype(np.float64),
                              d[rows, cols], K)
    assert want.shape[0] > 1000
    np.testing.assert_allclose(pts, want, rtol=1e-12, atol=1e-12)
