"""Depth + pose → 2-D obstacle grid and explored area (the paper's Sec. III-A grid map)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from oval_ros.geometry import CameraIntrinsics, ray_table
from oval_ros.mapping.grid import FloatArray, GrowingGrid, IntArray
from oval_ros.robot import DEFAULT_ROBOT

BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class ObstacleMapConfig:
    """Tunables of the obstacle map; the defaults are the simulated robot's
    (:data:`oval_ros.robot.DEFAULT_ROBOT`: its depth range and footprint)."""

    resolution: float = 0.05
    min_depth: float = DEFAULT_ROBOT.sensor.depth_min
    max_depth: float = DEFAULT_ROBOT.sensor.depth_max
    obstacle_min_height: float = 0.10
    obstacle_max_height: float = 1.5
    # Points this close to the floor plane are floor: they mark their cell seen-free.
    floor_tolerance: float = 0.05
    # Every pixel_stride-th row and column is used (speed); 1 = every pixel.
    pixel_stride: int = 2
    # Obstacles are inflated by this (the base's radius, plus a margin where wanted).
    robot_radius: float = DEFAULT_ROBOT.radius
    # Enclosed unexplored blobs up to this area (m²) are absorbed into the explored area.
    speck_max_area: float = 0.1
    # Floor returns needed in a remembered obstacle cell (without a new hit) to clear it.
    clear_free_hits: int = 20
    growth_margin: float = 2.0
    # Largest side of the map (m): a frame that would grow it further is refused (a pose
    # far away, corrupt or hostile, must not allocate gigabytes); 250 m at 5 cm is
    # 25 M cells (100 MB of layers), a large building's floor.
    max_extent: float = 250.0


@dataclass(frozen=True)
class OccupancyExport:
    """A map in ROS convention: data[row=iy, col=ix] is 0 free, 100 occupied, -1 unknown."""

    data: NDArray[np.int8]
    origin: tuple[float, float]
    resolution: float


def _validate_frame(
    depth: NDArray[np.floating], intrinsics: CameraIntrinsics, t_map_optical: FloatArray,
    floor_z: float,
) -> None:
    """Raise ValueError on any input that could corrupt the map; touches nothing."""
    if not isinstance(depth, np.ndarray) or depth.ndim != 2:
        raise ValueError("depth must be a 2-D numpy array")
    if not np.issubdtype(depth.dtype, np.floating):
        raise ValueError(f"depth must be floating point metres, got {depth.dtype}")
    if depth.shape != (intrinsics.height, intrinsics.width):
        raise ValueError(
            f"depth shape {depth.shape} != intrinsics (height, width) "
            f"{(intrinsics.height, intrinsics.width)}"
        )
    k = (intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy)
    if not all(math.isfinite(v) for v in k) or intrinsics.fx <= 0 or intrinsics.fy <= 0:
        raise ValueError(f"invalid intrinsics {intrinsics}")
    t = np.asarray(t_map_optical)
    if t.shape != (4, 4) or not np.all(np.isfinite(t)):
        raise ValueError("T_map_optical must be a finite 4x4 matrix")
    if not np.allclose(t[3], [0.0, 0.0, 0.0, 1.0]):
        raise ValueError("T_map_optical last row must be [0, 0, 0, 1]")
    r = t[:3, :3]
    if not np.allclose(r.T @ r, np.eye(3), atol=1e-4):
        raise ValueError("T_map_optical rotation is not orthonormal")
    if not math.isfinite(floor_z):
        raise ValueError("floor_z must be finite")


def _disk(radius_cells: float) -> NDArray[np.uint8]:
    """Structuring element of the cells whose centres lie within radius_cells."""
    n = math.floor(radius_cells)
    y, x = np.mgrid[-n : n + 1, -n : n + 1]
    return ((x * x + y * y) <= radius_cells * radius_cells).astype(np.uint8)


class ObstacleMap:
    """Obstacle and explored layers on a growing grid, updated one depth frame at a time."""

    def __init__(
        self, config: ObstacleMapConfig | None = None, anchor: tuple[float, float] = (0.0, 0.0)
    ) -> None:
        self.config = config or ObstacleMapConfig()
        self.grid = GrowingGrid(
            {"obstacle": (np.bool_, 0), "explored": (np.bool_, 0), "free_hits": (np.uint16, 0)},
            self.config.resolution,
            anchor,
            self.config.growth_margin,
            self.config.max_extent,
        )
        # Bumped on every change so that caches (inflation, planners) know to refresh.
        self.version = 0
        self._inflated_cache: tuple[int, BoolArray] | None = None
        res = self.config.resolution
        self._inflate_kernel = _disk((self.config.robot_radius + 0.5 * res) / res)

    @property
    def resolution(self) -> float:
        """Cell size in metres."""
        return self.grid.resolution

    @property
    def obstacle(self) -> BoolArray:
        """Raw obstacle layer (array view, row = iy)."""
        return self.grid.layers["obstacle"]  # type: ignore[return-value]

    @property
    def explored(self) -> BoolArray:
        """Explored layer (array view, row = iy)."""
        return self.grid.layers["explored"]  # type: ignore[return-value]

    def inflated(self) -> BoolArray:
        """Obstacles dilated by the robot radius (plus half a cell, so any point of an
        obstacle cell is at least robot_radius from the centre of a navigable cell)."""
        if self._inflated_cache is None or self._inflated_cache[0] != self.version:
            obs = self.obstacle
            if obs.size:
                obs = cv2.dilate(obs.astype(np.uint8), self._inflate_kernel).astype(bool)
            self._inflated_cache = (self.version, obs.copy())
        return self._inflated_cache[1]

    def navigable(self) -> BoolArray:
        """Explored cells clear of inflated obstacles."""
        return self.explored & ~self.inflated()

    def clear(self) -> None:
        """Forget everything (a new episode group)."""
        self.grid.reset()
        self.version += 1

    def integrate(
        self,
        depth: NDArray[np.floating],
        intrinsics: CameraIntrinsics,
        t_map_optical: FloatArray,
        floor_z: float = 0.0,
    ) -> None:
        """Fuse one depth frame (planar z metres; NaN, ≤ 0 invalid; +inf = no return).

        Raises ValueError, leaving the map untouched, on malformed input.
        """
        _validate_frame(depth, intrinsics, t_map_optical, floor_z)
        cfg = self.config
        t = np.asarray(t_map_optical, dtype=np.float64)
        res = self.resolution
        d = depth[::cfg.pixel_stride, ::cfg.pixel_stride]
        # float64 bounds compare a float32 image exactly without a float64 copy of it;
        # NaN and -inf fail both tests, +inf (no return) is far.
        d_min, d_max = np.float64(cfg.min_depth), np.float64(cfg.max_depth)
        ret = ((d >= d_min) & (d <= d_max)).ravel()
        # Ray ends: the return, max_depth along a ray that saw nothing that far, and the
        # camera itself (z = 0) for pixels that tell nothing: it is in the view anyway.
        z = np.where(ret, d.ravel(), np.where(d.ravel() > d_max, d_max, np.float64(0.0)))
        ray_x, ray_y = ray_table(intrinsics, cfg.pixel_stride)
        ray_x, ray_y = ray_x.ravel(), ray_y.ravel()
        r = t[:3, :3]
        ax, ay = self.grid.anchor
        # Map-frame ray directions per unit of z, in cells for x and y, metres for z.
        dir_x = (r[0, 0] / res) * ray_x + (r[0, 1] / res) * ray_y + r[0, 2] / res
        dir_y = (r[1, 0] / res) * ray_x + (r[1, 1] / res) * ray_y + r[1, 2] / res
        cam = ((t[0, 3] - ax) / res, (t[1, 3] - ay) / res)  # camera, cell units
        gx = z * dir_x
        gx += cam[0]
        gy = z * dir_y
        gy += cam[1]
        height = z * ((r[2, 0] * ray_x + r[2, 1] * ray_y) + r[2, 2])
        height += t[2, 3] - floor_z
        is_hit = (height >= cfg.obstacle_min_height) & (height <= cfg.obstacle_max_height)
        is_hit &= ret
        is_floor = np.abs(height) <= cfg.floor_tolerance
        is_floor &= ret
        lo = (min(float(gx.min()), cam[0]), min(float(gy.min()), cam[1]))
        hi = (max(float(gx.max()), cam[0]), max(float(gy.max()), cam[1]))
        c_lo, r_lo = math.floor(lo[0]), math.floor(lo[1])
        c_hi, r_hi = math.floor(hi[0]), math.floor(hi[1])
        self.grid.ensure((c_lo, r_lo), (c_hi, r_hi))
        ox, oy = self.grid.offset
        win = (slice(r_lo - oy, r_hi - oy + 1), slice(c_lo - ox, c_hi - ox + 1))
        hit, floor_n = self._count_cells(gx, gy, (c_lo, r_lo), (c_hi, r_hi), is_hit, is_floor)
        self._update_obstacles(win, hit, floor_n)
        self._raycast(cam, z, dir_x, dir_y, cfg.pixel_stride / intrinsics.fx)
        self.explored[win] |= hit | (floor_n > 0)
        pad = 0.5 / res  # specks are looked for half a metre around the view
        self._absorb_specks((math.floor(lo[0] - pad), math.floor(lo[1] - pad)),
                            (math.floor(hi[0] + pad), math.floor(hi[1] + pad)))
        self.version += 1

    @staticmethod
    def _count_cells(
        gx: FloatArray, gy: FloatArray, lo: tuple[int, int], hi: tuple[int, int],
        is_hit: BoolArray, is_floor: BoolArray,
    ) -> tuple[BoolArray, NDArray[np.int64]]:
        """Per cell of the window [lo, hi] (global cells): any obstacle hit, and the number
        of floor returns, of the ray ends at cell coordinates (gx, gy).

        One bincount over (cell, class) codes: the window is bounded by the depth range,
        so this costs the same in a small map and a building's.
        """
        w = hi[0] - lo[0] + 1
        n = (hi[1] - lo[1] + 1) * w
        code = np.floor(gy)
        code -= lo[1]
        code *= 4 * w
        col = np.floor(gx)
        col -= lo[0]
        col *= 4
        code += col
        code += is_hit
        code += 2 * is_floor.view(np.uint8)
        counts = np.bincount(code.astype(np.intp), minlength=4 * n).reshape(-1, w, 4)
        return counts[..., 1] + counts[..., 3] > 0, counts[..., 2] + counts[..., 3]

    def _update_obstacles(
        self, win: tuple[slice, slice], hit: BoolArray, floor_n: NDArray[np.int64]
    ) -> None:
        """New hits become obstacles; remembered obstacles need many floor returns to clear.

        ``hit`` and ``floor_n`` cover the layers' window ``win``.
        """
        obstacle = self.obstacle[win]
        free_hits = self.grid.layers["free_hits"][win]
        sel = obstacle & ~hit & (floor_n > 0)
        acc = np.minimum(free_hits[sel].astype(np.int64) + floor_n[sel],
                         np.iinfo(np.uint16).max)
        free_hits[sel] = acc.astype(np.uint16)
        cleared = np.zeros_like(sel)
        cleared[sel] = acc >= self.config.clear_free_hits
        obstacle[cleared] = False
        free_hits[cleared] = 0
        obstacle[hit] = True
        free_hits[hit] = 0

    def _flat(self, cells: IntArray) -> IntArray:
        """Flat array indices of cells, dropping any outside the storage."""
        keep = self.grid.inside(cells)
        r, c = self.grid.cell_to_index(cells[keep])
        return r * self.grid.shape[1] + c

    def _raycast(
        self, cam: tuple[float, float], z: FloatArray, dir_x: FloatArray, dir_y: FloatArray,
        bin_width: float,
    ) -> None:
        """Explored area: per azimuth bin, free from the camera up to the farthest ray end,
        stopping at the first obstacle cell (a 2-D ray cast against the obstacle layer).

        Ray ends are camera + z * (dir_x, dir_y) in cells; z = 0 ends add nothing.
        """
        if z.size == 0:
            return
        res = self.resolution
        n_bins = math.ceil(2.0 * math.pi / bin_width)
        # The azimuth of a ray end does not depend on its depth: that of its direction.
        b = np.arctan2(dir_y, dir_x)
        b += math.pi
        b *= n_bins / (2.0 * math.pi)
        dist = dir_x * dir_x
        dist += dir_y * dir_y
        np.sqrt(dist, out=dist)  # np.hypot is ~3x slower
        dist *= z
        dist *= res
        ranges = np.zeros(n_bins + 1)
        np.maximum.at(ranges, b.astype(np.intp), dist)
        ranges[0] = max(ranges[0], ranges[n_bins])  # atan2 = +pi wraps onto bin 0
        active = np.nonzero(ranges[:n_bins] > 0.0)[0]
        if active.size == 0:
            return
        theta = (active + 0.5) * (2.0 * math.pi / n_bins) - math.pi
        step = 0.5 * res
        s = (np.arange(math.ceil(ranges[active].max() / step)) + 0.5) * step
        ox, oy = self.grid.offset
        s_cells = s / res
        cols = np.floor(cam[0] + np.cos(theta)[:, None] * s_cells).astype(np.intp)
        rows = np.floor(cam[1] + np.sin(theta)[:, None] * s_cells).astype(np.intp)
        cols -= ox
        rows -= oy
        h, w = self.grid.shape
        inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
        np.clip(rows, 0, h - 1, out=rows)
        np.clip(cols, 0, w - 1, out=cols)
        # Obstacles within the robot's own footprint do not block its view.
        blocked = self.obstacle[rows, cols] & (s > self.config.robot_radius)
        first = np.where(blocked.any(axis=1), blocked.argmax(axis=1), s.size)
        seen = (
            (s <= ranges[active][:, None])
            & (np.arange(s.size) <= first[:, None])
            & inside
        )
        self.explored[rows[seen], cols[seen]] = True

    def _absorb_specks(self, lo_cell: tuple[int, int], hi_cell: tuple[int, int]) -> None:
        """Fill small unexplored holes fully enclosed by explored cells in the inclusive
        global cell box [lo_cell, hi_cell] (clipped to the storage) near this view."""
        max_cells = self.config.speck_max_area / (self.resolution**2)
        if max_cells < 1:
            return
        (r0_a, c0_a), (r1_a, c1_a) = (self.grid.cell_to_index(lo_cell),
                                      self.grid.cell_to_index(hi_cell))
        h, w = self.grid.shape
        r0, c0 = max(int(r0_a), 0), max(int(c0_a), 0)
        r1, c1 = min(int(r1_a) + 1, h), min(int(c1_a) + 1, w)
        window = self.explored[r0:r1, c0:c1]
        labels, n = ndimage.label(~window)
        if n == 0:
            return
        sizes = np.bincount(labels.ravel(), minlength=n + 1)
        # A component touching the window edge may continue outside: not enclosed.
        edge = np.unique(np.concatenate(
            [labels[0], labels[-1], labels[:, 0], labels[:, -1]]
        ))
        fill = sizes <= max_cells
        fill[0] = False
        fill[edge] = False
        window[fill[labels]] = True

    def mark_obstacle(self, xy: FloatArray) -> None:
        """Mark world points (N, 2) as obstacles (e.g. where a forward move was blocked)."""
        pts = np.atleast_2d(np.asarray(xy, dtype=np.float64))
        if pts.shape[1] != 2 or not np.all(np.isfinite(pts)):
            raise ValueError("points must be finite (N, 2)")
        self.grid.ensure_points(pts)
        flat = self._flat(self.grid.world_to_cell(pts))
        self.obstacle.reshape(-1)[flat] = True
        self.explored.reshape(-1)[flat] = True
        self.grid.layers["free_hits"].reshape(-1)[flat] = 0
        self.version += 1

    def to_occupancy(self, inflated: bool = False) -> OccupancyExport:
        """ROS-convention export: 0 free, 100 occupied (raw or inflated), -1 unknown."""
        data = np.full(self.grid.shape, -1, dtype=np.int8)
        data[self.explored] = 0
        data[self.inflated() if inflated else self.obstacle] = 100
        return OccupancyExport(data, self.grid.origin, self.resolution)

    @classmethod
    def from_occupancy(
        cls, occ: OccupancyExport, config: ObstacleMapConfig | None = None
    ) -> ObstacleMap:
        """Rebuild a map from an export (e.g. a loaded map file); the resolution comes
        from the export, the rest of the tunables from ``config``."""
        data = np.asarray(occ.data)
        if data.ndim != 2:
            raise ValueError("occupancy data must be 2-D")
        base = config or ObstacleMapConfig()
        cfg = ObstacleMapConfig(**{**base.__dict__, "resolution": float(occ.resolution)})
        m = cls(cfg, anchor=(float(occ.origin[0]), float(occ.origin[1])))
        h, w = data.shape
        if h and w:
            m.grid.ensure((0, 0), (w - 1, h - 1))
            r0, c0 = -m.grid.offset[1], -m.grid.offset[0]
            m.obstacle[r0 : r0 + h, c0 : c0 + w] = data >= 100
            m.explored[r0 : r0 + h, c0 : c0 + w] = data >= 0
        m.version += 1
        return m

    def world_to_index(self, xy: FloatArray) -> tuple[IntArray, IntArray]:
        """World points → (rows, cols) array indices (may lie outside the storage)."""
        return self.grid.cell_to_index(self.grid.world_to_cell(xy))

    def index_to_world(self, rows: IntArray, cols: IntArray) -> FloatArray:
        """Array indices → world xy of cell centres (N, 2)."""
        return self.grid.cell_to_world(self.grid.index_to_cell(rows, cols))
