"""Depth + pose → 2-D obstacle grid and explored area (the paper's Sec. III-A grid map)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from oval_ros.geometry import CameraIntrinsics, backproject_pixels, transform_points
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
        s = cfg.pixel_stride
        d = depth[::s, ::s].astype(np.float64)
        rows, cols = np.mgrid[0 : d.shape[0], 0 : d.shape[1]]
        with np.errstate(invalid="ignore"):
            ret = np.isfinite(d) & (d >= cfg.min_depth) & (d <= cfg.max_depth)
            # No return, or beyond range: the ray saw nothing up to max_depth.
            far = np.isposinf(d) | (np.isfinite(d) & (d > cfg.max_depth))
        z = np.where(ret, d, cfg.max_depth)
        use = ret | far
        pts = transform_points(
            t, backproject_pixels(cols[use] * s, rows[use] * s, z[use], intrinsics)
        )
        is_ret = ret[use]
        height = pts[:, 2] - floor_z
        cam = t[:3, 3]
        is_hit = is_ret & (height >= cfg.obstacle_min_height) & (
            height <= cfg.obstacle_max_height
        )
        is_floor = is_ret & (np.abs(height) <= cfg.floor_tolerance)

        seen_xy = np.vstack([cam[None, :2], pts[:, :2]])
        self.grid.ensure_points(seen_xy)
        flat = self._flat(self.grid.world_to_cell(pts[:, :2]))  # all inside after ensure
        self._update_obstacles(flat[is_hit], flat[is_floor])
        self._raycast(cam[:2], pts[:, :2], s / intrinsics.fx)
        self.explored.reshape(-1)[flat[is_hit | is_floor]] = True
        lo = np.array([seen_xy[:, 0].min(), seen_xy[:, 1].min()])
        hi = np.array([seen_xy[:, 0].max(), seen_xy[:, 1].max()])
        self._absorb_specks(lo, hi)
        self.version += 1

    def _update_obstacles(self, hit_flat: IntArray, floor_flat: IntArray) -> None:
        """New hits become obstacles; remembered obstacles need many floor returns to clear.

        Arguments are flat indices into the layers.
        """
        obstacle = self.obstacle.reshape(-1)
        free_hits = self.grid.layers["free_hits"].reshape(-1)
        floor_cells, counts = np.unique(floor_flat, return_counts=True)
        hit_now = np.zeros(obstacle.size, dtype=bool)
        hit_now[hit_flat] = True
        sel = obstacle[floor_cells] & ~hit_now[floor_cells]
        cells, n = floor_cells[sel], counts[sel]
        acc = np.minimum(free_hits[cells].astype(np.int64) + n, np.iinfo(np.uint16).max)
        free_hits[cells] = acc.astype(np.uint16)
        cleared = cells[acc >= self.config.clear_free_hits]
        obstacle[cleared] = False
        free_hits[cleared] = 0
        obstacle[hit_flat] = True
        free_hits[hit_flat] = 0

    def _flat(self, cells: IntArray) -> IntArray:
        """Flat array indices of cells, dropping any outside the storage."""
        keep = self.grid.inside(cells)
        r, c = self.grid.cell_to_index(cells[keep])
        return r * self.grid.shape[1] + c

    def _raycast(self, cam_xy: FloatArray, end_xy: FloatArray, bin_width: float) -> None:
        """Explored area: per azimuth bin, free from the camera up to the farthest ray end,
        stopping at the first obstacle cell (a 2-D ray cast against the obstacle layer)."""
        if end_xy.shape[0] == 0:
            return
        rel_x, rel_y = end_xy[:, 0] - cam_xy[0], end_xy[:, 1] - cam_xy[1]
        dist = np.hypot(rel_x, rel_y)
        n_bins = math.ceil(2.0 * math.pi / bin_width)
        b = ((np.arctan2(rel_y, rel_x) + math.pi) * (n_bins / (2.0 * math.pi))).astype(np.int64)
        ranges = np.zeros(n_bins + 1)
        np.maximum.at(ranges, b, dist)
        ranges[0] = max(ranges[0], ranges[n_bins])  # atan2 = +pi wraps onto bin 0
        active = np.nonzero(ranges[:n_bins] > 0.0)[0]
        if active.size == 0:
            return
        theta = (active + 0.5) * (2.0 * math.pi / n_bins) - math.pi
        res = self.resolution
        step = 0.5 * res
        s = (np.arange(math.ceil(ranges[active].max() / step)) + 0.5) * step
        ax, ay = self.grid.anchor
        ox, oy = self.grid.offset
        cols = np.floor((cam_xy[0] - ax + np.cos(theta)[:, None] * s) / res).astype(np.int64)
        rows = np.floor((cam_xy[1] - ay + np.sin(theta)[:, None] * s) / res).astype(np.int64)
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

    def _absorb_specks(self, lo_xy: FloatArray, hi_xy: FloatArray) -> None:
        """Fill small unexplored holes fully enclosed by explored cells near this view."""
        max_cells = self.config.speck_max_area / (self.resolution**2)
        if max_cells < 1:
            return
        lo = self.grid.world_to_cell(lo_xy - 0.5)
        hi = self.grid.world_to_cell(hi_xy + 0.5)
        (r0_a, c0_a), (r1_a, c1_a) = self.grid.cell_to_index(lo), self.grid.cell_to_index(hi)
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
