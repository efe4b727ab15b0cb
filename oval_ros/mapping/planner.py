"""Shortest paths on the inflated obstacle grid: 8-connected Dijkstra (scipy csgraph) with
line-of-sight smoothing, distance fields, and goal regions around targets."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import distance_transform_edt
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from oval_ros.mapping.grid import FloatArray, IntArray, nearest_true
from oval_ros.mapping.obstacle_map import BoolArray, ObstacleMap


class UnknownMode(Enum):
    """How unexplored cells (not inflated obstacles) are treated by the planner."""

    FREE = "free"
    BLOCKED = "blocked"
    COSTLY = "costly"


@dataclass(frozen=True)
class PlannerConfig:
    """Planner tunables; unknown cells are blocked by default (paths stay in seen space)."""

    unknown: UnknownMode = UnknownMode.BLOCKED
    unknown_cost: float = 3.0  # cost multiplier of an unknown cell in COSTLY mode
    # Start/goal points off the passable area are moved to the nearest passable cell
    # within this radius (the robot may drift into the inflation margin).
    snap_radius: float = 0.5
    smooth: bool = True
    # Soft clearance (m): navigable cells this near the inflated obstacles cost
    # ``clearance_cost`` times more and smoothing never cuts into them from cheaper cells,
    # so a path keeps off walls and door frames where there is room (a path follower that
    # cuts corners then still clears them) and narrow passages stay passable.
    clearance: float = 0.0
    clearance_cost: float = 4.0


@dataclass(frozen=True)
class PlannedPath:
    """Waypoints from start to goal in the map frame (N, 2), their global cells (N, 2) as
    (ix, iy), and the length of the polyline in metres."""

    points: FloatArray
    cells: IntArray
    length: float


def path_length(points: ArrayLike) -> float:
    """Length in metres of a polyline (N, 2)."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    return float(np.sum(np.hypot(*np.diff(p, axis=0).T))) if p.shape[0] > 1 else 0.0


def cell_costs(omap: ObstacleMap, cfg: PlannerConfig) -> FloatArray:
    """Per-cell traversal cost multiplier (1 = navigable, inf = blocked)."""
    cost = np.full(omap.grid.shape, np.inf)
    navigable = omap.navigable()
    cost[navigable] = 1.0
    if cfg.clearance > 0.0 and navigable.any():
        room = distance_transform_edt(~omap.inflated()) * omap.resolution
        cost[navigable & (room <= cfg.clearance)] = cfg.clearance_cost
    unknown = ~omap.explored & ~omap.inflated()
    if cfg.unknown is UnknownMode.FREE:
        cost[unknown] = 1.0
    elif cfg.unknown is UnknownMode.COSTLY:
        cost[unknown] = cfg.unknown_cost
    return cost


_MOVES = [(0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1)]


def _graph(cost: FloatArray, resolution: float) -> tuple[csr_matrix, NDArray[np.int32]]:
    """Directed 8-connected graph over the finite-cost cells (node k = k-th such cell in
    row-major order) and the node id of each cell (-1 = none). A diagonal step needs both
    orthogonal neighbours passable, so paths never cut an obstacle corner. Edges are laid
    out node by node, so the CSR arrays are built without sorting."""
    h, w = cost.shape
    # A blocked one-cell border lets neighbours be flat offsets with no bounds checks.
    pc = np.pad(cost, 1, constant_values=np.inf).reshape(-1)
    ok = np.isfinite(pc)
    wp = w + 2
    cells = np.flatnonzero(ok)
    node = np.full(pc.size, -1, dtype=np.int32)
    node[cells] = np.arange(cells.size, dtype=np.int32)
    offs = np.array([dr * wp + dc for dr, dc in _MOVES], dtype=np.int64)
    nbr = cells[:, None] + offs[None, :]
    valid = ok[nbr]
    for k, (dr, dc) in enumerate(_MOVES):
        if dr and dc:
            valid[:, k] &= ok[cells + dr * wp] & ok[cells + dc]
    steps = np.array([math.hypot(dr, dc) for dr, dc in _MOVES]) * resolution
    c_cells = pc[cells]
    if cells.size and np.all(c_cells == c_cells[0]):
        # Uniform cost (free/blocked modes): weights are the step lengths, no gather.
        wt = np.broadcast_to(steps * c_cells[0], valid.shape)
    else:
        wt = steps[None, :] * 0.5 * (c_cells[:, None] + pc[nbr])
    indptr = np.concatenate([[0], np.cumsum(valid.sum(axis=1))])
    graph = csr_matrix((wt[valid], node[nbr[valid]], indptr), shape=(cells.size,) * 2)
    return graph, node.reshape(h + 2, w + 2)[1:-1, 1:-1]


def _snap(cost: FloatArray, row: int, col: int, radius_cells: int) -> tuple[int, int] | None:
    h, w = cost.shape
    if 0 <= row < h and 0 <= col < w and np.isfinite(cost[row, col]):
        return row, col
    return nearest_true(np.isfinite(cost), row, col, radius_cells)


@dataclass
class DistanceField:
    """Path distances (metres, inf = unreachable) from a start over the grid's array."""

    omap: ObstacleMap
    cost: FloatArray
    dist: FloatArray
    predecessors: NDArray[np.int64]
    start_xy: tuple[float, float]
    start_index: tuple[int, int]

    def at(self, xy: ArrayLike) -> FloatArray:
        """Path distance to world points (N, 2) (their cells); inf off the grid."""
        p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        rows, cols = self.omap.world_to_index(p)
        h, w = self.dist.shape
        inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
        out = np.full(p.shape[0], np.inf)
        out[inside] = self.dist[rows[inside], cols[inside]]
        return out

    def cell_path(self, row: int, col: int) -> list[tuple[int, int]]:
        """Array cells from the start to (row, col); empty when unreachable."""
        if not np.isfinite(self.dist[row, col]):
            return []
        w = self.dist.shape[1]
        node = row * w + col
        out = [(row, col)]
        while self.predecessors.reshape(-1)[node] >= 0:
            node = int(self.predecessors.reshape(-1)[node])
            out.append(divmod(node, w))
        return out[::-1]


def distance_field(
    omap: ObstacleMap, start_xy: tuple[float, float], cfg: PlannerConfig | None = None
) -> DistanceField | None:
    """Dijkstra from ``start_xy`` over the whole grid; None when the start cannot be placed
    on a passable cell within the snap radius."""
    c = cfg or PlannerConfig()
    cost = cell_costs(omap, c)
    if cost.size == 0:
        return None
    row, col = omap.world_to_index(np.asarray(start_xy, dtype=np.float64))
    start = _snap(cost, int(row), int(col), math.ceil(c.snap_radius / omap.resolution))
    if start is None:
        return None
    graph, node = _graph(cost, omap.resolution)
    d_nodes, p_nodes = dijkstra(
        graph, directed=True, indices=int(node[start]), return_predecessors=True
    )
    # Back to the grid: distance per cell, predecessor as a flat cell index (-1 = none).
    cell_of_node = np.flatnonzero(node.reshape(-1) >= 0)
    dist = np.full(cost.size, np.inf)
    dist[cell_of_node] = d_nodes
    pred = np.full(cost.size, -1, dtype=np.int64)
    has = p_nodes >= 0
    pred[cell_of_node[has]] = cell_of_node[p_nodes[has]]
    return DistanceField(
        omap, cost, dist.reshape(cost.shape), pred.reshape(cost.shape),
        (start_xy[0], start_xy[1]), start,
    )


def _visible(cost: FloatArray, a: FloatArray, b: FloatArray, level: bool = False
             ) -> NDArray[np.bool_]:
    """Whether the straight segments from array point a (2,) to each of b (N, 2) (in cell
    units, (col, row) with cell centres at integer + 0.5) cross only passable cells (with
    ``level``: none dearer than the cheaper of its two ends, so smoothing leaves and enters
    the clearance band along the planned cells)."""
    length = np.hypot(b[:, 0] - a[0], b[:, 1] - a[1])
    n = max(math.ceil(length.max() * 4.0) + 1, 2)
    t = np.linspace(0.0, 1.0, n)
    cols = np.floor(a[0] + (b[:, 0:1] - a[0]) * t).astype(np.int64)
    rows = np.floor(a[1] + (b[:, 1:2] - a[1]) * t).astype(np.int64)
    h, w = cost.shape
    inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
    crossed = cost[np.clip(rows, 0, h - 1), np.clip(cols, 0, w - 1)]
    ok = np.isfinite(crossed) & inside
    if level:
        ok &= crossed <= np.minimum(crossed[:, :1], crossed[:, -1:])
    return ok.all(axis=1)


def smooth_path(cost: FloatArray, pts: FloatArray, level: bool = False) -> FloatArray:
    """String pulling: from each kept point jump to the farthest later point in sight
    (``level``: see :func:`_visible`)."""
    keep = [0]
    i = 0
    n = pts.shape[0]
    while i < n - 1:
        vis = _visible(cost, pts[i], pts[i + 1 :], level)
        j = i + 1 + (int(np.nonzero(vis)[0].max()) if vis.any() else 0)
        keep.append(j)
        i = j
    return pts[keep]


def segment_clear(omap: ObstacleMap, points: ArrayLike, cfg: PlannerConfig | None = None
                  ) -> bool:
    """Whether every segment of a world polyline crosses only passable cells now."""
    c = cfg or PlannerConfig()
    cost = cell_costs(omap, c)
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if cost.size == 0 or p.shape[0] == 0:
        return False
    a = _to_array_units(omap, p)
    if p.shape[0] == 1:
        return bool(_visible(cost, a[0], a[:1])[0])
    return all(bool(_visible(cost, a[k], a[k + 1 : k + 2])[0]) for k in range(len(a) - 1))


def _to_array_units(omap: ObstacleMap, xy: FloatArray) -> FloatArray:
    """World xy → continuous (col, row) array coordinates."""
    ox, oy = omap.grid.origin
    return np.stack([(xy[:, 0] - ox), (xy[:, 1] - oy)], axis=-1) / omap.resolution


def goal_region(omap: ObstacleMap, target_xy: tuple[float, float], radius: float
                ) -> BoolArray:
    """Navigable cells whose centres lie within ``radius`` of the target."""
    nav = omap.navigable()
    h, w = nav.shape
    if nav.size == 0:
        return nav
    ox, oy = omap.grid.origin
    res = omap.resolution
    cx = ox + (np.arange(w) + 0.5) * res - target_xy[0]
    cy = oy + (np.arange(h) + 0.5) * res - target_xy[1]
    return nav & ((cy[:, None] ** 2 + cx[None, :] ** 2) <= radius * radius)


def _path_from_field(
    field: DistanceField, goal_cell: tuple[int, int], end_xy: FloatArray | None,
    cfg: PlannerConfig,
) -> PlannedPath | None:
    cells = field.cell_path(*goal_cell)
    if not cells:
        return None
    omap = field.omap
    rc = np.array(cells, dtype=np.int64)
    pts = np.stack([rc[:, 1] + 0.5, rc[:, 0] + 0.5], axis=-1)  # (col, row) array units
    start = _to_array_units(omap, np.array([field.start_xy]))[0]
    if field.start_index == (int(rc[0, 0]), int(rc[0, 1])):
        pts[0] = start  # begin exactly at the robot when it stands on a passable cell
    else:
        pts = np.vstack([start, pts])
    if end_xy is not None:
        pts[-1] = _to_array_units(omap, end_xy[None, :])[0]
    if cfg.smooth:
        pts = smooth_path(field.cost, pts, level=cfg.clearance > 0.0)
    ox, oy = omap.grid.origin
    world = pts * omap.resolution + np.array([ox, oy])
    return PlannedPath(world, omap.grid.world_to_cell(world), path_length(world))


def plan_path(
    omap: ObstacleMap,
    start_xy: tuple[float, float],
    goal_xy: tuple[float, float],
    cfg: PlannerConfig | None = None,
    goal_radius: float | None = None,
    field: DistanceField | None = None,
) -> PlannedPath | None:
    """Shortest path from start to the goal point, or, with ``goal_radius``, to the
    nearest (by path) navigable cell within that radius of the goal (for goals that are
    obstacles themselves). None when unreachable. A field from the same start and map
    version may be passed to reuse one Dijkstra for several goals."""
    c = cfg or PlannerConfig()
    f = field if field is not None else distance_field(omap, start_xy, c)
    if f is None:
        return None
    if goal_radius is not None:
        region = goal_region(omap, goal_xy, goal_radius)
        d = np.where(region, f.dist, np.inf)
        k = int(np.argmin(d))
        if not np.isfinite(d.reshape(-1)[k]):
            return None
        return _path_from_field(f, divmod(k, d.shape[1]), None, c)
    row, col = omap.world_to_index(np.asarray(goal_xy, dtype=np.float64))
    goal = _snap(f.cost, int(row), int(col), math.ceil(c.snap_radius / omap.resolution))
    if goal is None:
        return None
    exact = goal == (int(row), int(col))
    end = np.asarray(goal_xy, dtype=np.float64) if exact else None
    return _path_from_field(f, goal, end, c)


def nearest_reachable_cell(
    omap: ObstacleMap,
    target_xy: tuple[float, float],
    start_xy: tuple[float, float],
    radius: float,
    cfg: PlannerConfig | None = None,
) -> tuple[float, float] | None:
    """Centre of the reachable navigable cell nearest (Euclidean) to the target, within
    ``radius``; None when there is none."""
    f = distance_field(omap, start_xy, cfg)
    if f is None:
        return None
    ok = goal_region(omap, target_xy, radius) & np.isfinite(f.dist)
    rows, cols = np.nonzero(ok)
    if rows.size == 0:
        return None
    xy = omap.index_to_world(rows, cols)
    k = int(np.argmin(np.sum((xy - np.asarray(target_xy)) ** 2, axis=1)))
    return float(xy[k, 0]), float(xy[k, 1])
