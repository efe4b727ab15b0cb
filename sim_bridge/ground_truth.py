"""Evaluation ground truth from a World: free space, geodesic distance, success, SPL (no ROS).

Pure geometry on the World data (no pybullet), for the evaluator only; robot code never
reads it. The free set is where the robot *centre* may stand: inside a room of the floor
and farther than the robot radius from every wall or object part whose vertical extent
meets the height band. Grids are indexed ``free[row, col]`` with rows along +y and
columns along +x; cell (row, col) has its centre at
``(origin_x + (col + 0.5) * resolution, origin_y + (row + 0.5) * resolution)``.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import dijkstra

from oval_ros.robot import DEFAULT_ROBOT
from sim_bridge.world import ObjectInstance, Part, World

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

SUCCESS_DISTANCE = 1.0  # m; the paper's success radius around any goal instance
SNAP_RADIUS = 0.25  # m; a start pose off the discrete free set snaps to free cells this near


@dataclass(frozen=True, eq=False)
class GroundTruthGrid:
    """Boolean free-space grid of one floor (see the module docstring for indexing)."""

    free: BoolArray
    origin_x: float
    origin_y: float
    resolution: float

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols)."""
        return (int(self.free.shape[0]), int(self.free.shape[1]))

    def world_to_cell(self, x: float, y: float) -> tuple[int, int]:
        """(row, col) of the cell containing map point (x, y); may lie outside the grid."""
        col = math.floor((x - self.origin_x) / self.resolution)
        row = math.floor((y - self.origin_y) / self.resolution)
        return (row, col)

    def cell_to_world(self, row: int, col: int) -> tuple[float, float]:
        """Map (x, y) of a cell centre."""
        return (
            self.origin_x + (col + 0.5) * self.resolution,
            self.origin_y + (row + 0.5) * self.resolution,
        )

    def in_bounds(self, row: int, col: int) -> bool:
        """Whether (row, col) indexes the grid."""
        return 0 <= row < self.shape[0] and 0 <= col < self.shape[1]

    def cell_centres(self) -> tuple[FloatArray, FloatArray]:
        """(xs, ys) arrays of the grid's shape holding every cell centre."""
        rows, cols = self.shape
        xs = self.origin_x + (np.arange(cols) + 0.5) * self.resolution
        ys = self.origin_y + (np.arange(rows) + 0.5) * self.resolution
        gx, gy = np.meshgrid(xs, ys)
        return gx, gy

    @cached_property
    def graph(self) -> csr_matrix:
        """8-connected graph of free cells; diagonals need both side cells free (no corner
        cutting); edge cost resolution or resolution * sqrt(2)."""
        free = self.free
        rows, cols = self.shape
        index = np.arange(rows * cols).reshape(rows, cols)
        src: list[NDArray[np.int64]] = []
        dst: list[NDArray[np.int64]] = []
        cost: list[FloatArray] = []
        for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
            r0, r1 = 0, rows - dr
            c0, c1 = max(0, -dc), cols - max(0, dc)
            a = free[r0:r1, c0:c1]
            b = free[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
            ok = a & b
            if dr and dc:  # both orthogonal neighbours must be free too
                ok &= free[r0 + dr : r1 + dr, c0:c1] & free[r0:r1, c0 + dc : c1 + dc]
            i = index[r0:r1, c0:c1][ok]
            src.append(i)
            dst.append(index[r0 + dr : r1 + dr, c0 + dc : c1 + dc][ok])
            step = self.resolution * (math.sqrt(2.0) if dr and dc else 1.0)
            cost.append(np.full(i.shape, step))
        n = rows * cols
        matrix = coo_matrix(
            (np.concatenate(cost), (np.concatenate(src), np.concatenate(dst))), shape=(n, n)
        )
        return matrix.tocsr()


def part_footprint_distance(part: Part, xs: FloatArray, ys: FloatArray) -> FloatArray:
    """Horizontal distance from points (xs, ys) to a part's footprint (0 inside)."""
    dx = xs - part.center[0]
    dy = ys - part.center[1]
    if part.shape == "cylinder":
        return np.maximum(np.hypot(dx, dy) - part.half_extents[0], 0.0)
    c, s = math.cos(part.yaw), math.sin(part.yaw)
    qx = np.abs(c * dx + s * dy) - part.half_extents[0]
    qy = np.abs(-s * dx + c * dy) - part.half_extents[1]
    return np.hypot(np.maximum(qx, 0.0), np.maximum(qy, 0.0))


def _footprint_radius(part: Part) -> float:
    hx, hy = part.half_extents[0], part.half_extents[1]
    return hx if part.shape == "cylinder" else math.hypot(hx, hy)


def _meets_band(part: Part, z_lo: float, z_hi: float) -> bool:
    top = part.center[2] + part.half_extents[2]
    return top > z_lo and part.center[2] - part.half_extents[2] < z_hi


def _floor_parts(world: World, floor: int) -> Iterable[Part]:
    for wall in world.walls:
        if wall.floor == floor:
            yield wall.part
    for obj in world.objects:
        if obj.floor == floor:
            yield from obj.parts


def free_space_grid(
    world: World,
    floor: int,
    resolution: float = 0.05,
    robot_radius: float = DEFAULT_ROBOT.radius,
    height_band: tuple[float, float] = (0.02, 1.5),
) -> GroundTruthGrid:
    """Free cells for the robot centre on ``floor``; ``height_band`` is above the floor."""
    x_min, y_min, x_max, y_max = world.floor_bounds(floor)
    cols = max(1, math.ceil((x_max - x_min) / resolution - 1e-9))
    rows = max(1, math.ceil((y_max - y_min) / resolution - 1e-9))
    empty = GroundTruthGrid(np.zeros((rows, cols), bool), x_min, y_min, resolution)
    xs, ys = empty.cell_centres()
    inside = np.zeros((rows, cols), bool)
    for room in world.rooms:
        if room.floor == floor:
            in_x = (xs >= room.x_min) & (xs <= room.x_max)
            inside |= in_x & (ys >= room.y_min) & (ys <= room.y_max)
    z0 = world.floor_z(floor)
    blocked = np.zeros((rows, cols), bool)
    for part in _floor_parts(world, floor):
        if not _meets_band(part, z0 + height_band[0], z0 + height_band[1]):
            continue
        reach = _footprint_radius(part) + robot_radius
        r0, c0 = empty.world_to_cell(part.center[0] - reach, part.center[1] - reach)
        r1, c1 = empty.world_to_cell(part.center[0] + reach, part.center[1] + reach)
        r0, c0 = max(r0, 0), max(c0, 0)
        r1, c1 = min(r1 + 1, rows), min(c1 + 1, cols)
        if r0 >= r1 or c0 >= c1:
            continue
        window = part_footprint_distance(part, xs[r0:r1, c0:c1], ys[r0:r1, c0:c1])
        blocked[r0:r1, c0:c1] |= window < robot_radius
    return GroundTruthGrid(inside & ~blocked, x_min, y_min, resolution)


def geodesic_distance_from_mask(grid: GroundTruthGrid, sources: BoolArray) -> FloatArray:
    """Shortest 8-connected path length (m) from the nearest free source cell; inf where
    unreachable or blocked. Multi-source Dijkstra on :attr:`GroundTruthGrid.graph`."""
    seeds = np.flatnonzero(sources & grid.free)
    if seeds.size == 0:
        return np.full(grid.shape, np.inf)
    dist = dijkstra(grid.graph, directed=False, indices=seeds, min_only=True)
    return np.asarray(dist, dtype=np.float64).reshape(grid.shape)


def geodesic_distance_field(
    grid: GroundTruthGrid, sources_xy: Sequence[Sequence[float]]
) -> FloatArray:
    """Geodesic distance (m) from the nearest of the map points ``sources_xy`` to every cell;
    sources outside the grid or on blocked cells are ignored."""
    mask = np.zeros(grid.shape, bool)
    for x, y in sources_xy:
        row, col = grid.world_to_cell(float(x), float(y))
        if grid.in_bounds(row, col):
            mask[row, col] = True
    return geodesic_distance_from_mask(grid, mask)


def object_distance(obj: ObjectInstance, xs: FloatArray, ys: FloatArray) -> FloatArray:
    """Horizontal distance from points to an instance: the nearer of its footprint (union of
    all its parts, any height) and its bounding-box centre."""
    dist = np.hypot(xs - obj.position[0], ys - obj.position[1])
    for part in obj.parts:
        dist = np.minimum(dist, part_footprint_distance(part, xs, ys))
    return dist


def _goal_instances(world: World, category: str, floor: int) -> list[ObjectInstance]:
    return [o for o in world.objects_of(category) if o.floor == floor]


def is_success(
    world: World,
    category: str,
    floor: int,
    x: float,
    y: float,
    success_distance: float = SUCCESS_DISTANCE,
) -> bool:
    """Whether a STOP with the robot centre at (x, y) on ``floor`` succeeds: within
    ``success_distance`` (horizontal) of the footprint or centre of any ``category`` instance."""
    px, py = np.array([x], float), np.array([y], float)
    return any(
        float(object_distance(o, px, py)[0]) <= success_distance
        for o in _goal_instances(world, category, floor)
    )


@dataclass(eq=False)
class FloorGroundTruth:
    """Free grid of one floor plus cached per-category success masks and distance fields."""

    world: World
    floor: int
    grid: GroundTruthGrid
    success_distance: float = SUCCESS_DISTANCE
    _fields: dict[str, FloatArray] = field(default_factory=dict)

    def success_mask(self, category: str) -> BoolArray:
        """Free cells whose centre is a successful STOP position for ``category``."""
        xs, ys = self.grid.cell_centres()
        near = np.zeros(self.grid.shape, bool)
        for obj in _goal_instances(self.world, category, self.floor):
            near |= object_distance(obj, xs, ys) <= self.success_distance
        return near & self.grid.free

    def distance_to_goal(self, category: str) -> FloatArray:
        """Geodesic distance field to the nearest success cell of ``category`` (cached)."""
        if category not in self._fields:
            self._fields[category] = geodesic_distance_from_mask(
                self.grid, self.success_mask(category)
            )
        return self._fields[category]

    def path_length_from(
        self, category: str, x: float, y: float, snap_radius: float = SNAP_RADIUS
    ) -> float:
        """l of SPL from (x, y): the field at its cell, or, when that cell is not free (the
        grid is conservative), the best of free cells within ``snap_radius`` plus the offset."""
        dist = self.distance_to_goal(category)
        row, col = self.grid.world_to_cell(x, y)
        if self.grid.in_bounds(row, col) and self.grid.free[row, col]:
            return float(dist[row, col])
        reach = math.ceil(snap_radius / self.grid.resolution)
        best = math.inf
        for r in range(max(0, row - reach), min(self.grid.shape[0], row + reach + 1)):
            for c in range(max(0, col - reach), min(self.grid.shape[1], col + reach + 1)):
                cx, cy = self.grid.cell_to_world(r, c)
                offset = math.hypot(cx - x, cy - y)
                if offset <= snap_radius and math.isfinite(dist[r, c]):
                    best = min(best, float(dist[r, c]) + offset)
        return best


# Ground truth of the most recently used worlds (all their floors and parameter variants),
# keyed by world content hash. A floor holds its free-cell graph (1-2 MB) and a distance
# field (0.3-0.5 MB) per goal asked, so the bound is in worlds: the loaded one plus the one
# before it (a refused reset keeps it; a dataset is run world by world). A bound of 16
# floors kept ~230 MB alive over resets into ever new worlds (issue 27).
GROUND_TRUTH_CACHE_WORLDS = 2
_CACHE: OrderedDict[str, dict[tuple, FloorGroundTruth]] = OrderedDict()


def cached_worlds() -> tuple[str, ...]:
    """Content hashes of the worlds whose ground truth is cached, least recent first."""
    return tuple(_CACHE)


def floor_ground_truth(
    world: World,
    floor: int,
    resolution: float = 0.05,
    robot_radius: float = DEFAULT_ROBOT.radius,
    height_band: tuple[float, float] = (0.02, 1.5),
    success_distance: float = SUCCESS_DISTANCE,
) -> FloorGroundTruth:
    """The ground truth of a floor, cached per world content hash (see
    :data:`GROUND_TRUTH_CACHE_WORLDS`), floor and parameters."""
    world_key = world.content_hash()
    floors = _CACHE.pop(world_key, {})
    _CACHE[world_key] = floors
    while len(_CACHE) > GROUND_TRUTH_CACHE_WORLDS:
        _CACHE.popitem(last=False)
    key = (floor, resolution, robot_radius, height_band, success_distance)
    if key not in floors:
        grid = free_space_grid(world, floor, resolution, robot_radius, height_band)
        floors[key] = FloorGroundTruth(world, floor, grid, success_distance)
    return floors[key]


def success_points(world: World, category: str, floor: int) -> FloatArray:
    """(N, 2) map x, y of every free cell centre that is a successful STOP for ``category``."""
    gt = floor_ground_truth(world, floor)
    rows, cols = np.nonzero(gt.success_mask(category))
    xs, ys = gt.grid.cell_centres()
    return np.stack([xs[rows, cols], ys[rows, cols]], axis=1)


def shortest_path_length(
    world: World, floor: int, start_xy: Sequence[float], category: str
) -> float:
    """l of SPL: geodesic distance from ``start_xy`` to the nearest success point (inf if
    none is reachable), on the default ground-truth grid."""
    gt = floor_ground_truth(world, floor)
    return gt.path_length_from(category, float(start_xy[0]), float(start_xy[1]))


def spl(success: bool, shortest: float, travelled: float) -> float:
    """Success weighted by path length, S * l / max(p, l) (S success, l shortest path length,
    p travelled length); 1 for a success with l = p = 0."""
    if not math.isfinite(shortest) or shortest < 0.0 or travelled < 0.0:
        raise ValueError(f"need finite l >= 0 and p >= 0, got l={shortest}, p={travelled}")
    if not success:
        return 0.0
    longest = max(travelled, shortest)
    return 1.0 if longest == 0.0 else shortest / longest
