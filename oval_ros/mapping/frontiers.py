"""Frontier cells, DBSCAN frontier waypoints, and the episode group's tried-frontier set."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from oval_ros.mapping.grid import FloatArray, IntArray, nearest_true
from oval_ros.mapping.obstacle_map import BoolArray, ObstacleMap

_CROSS = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], dtype=np.uint8)


@dataclass(frozen=True)
class FrontierConfig:
    """DBSCAN and filtering parameters of frontier extraction."""

    dbscan_eps: float = 0.15  # metres; joins frontier cells up to two cells apart
    dbscan_min_samples: int = 3
    min_cluster_cells: int = 8  # smaller clusters (< 0.4 m of frontier) are dropped
    # How far the robot's cell may be snapped to reach the navigable area (metres).
    start_snap_radius: float = 0.5


@dataclass(frozen=True)
class Frontier:
    """One frontier waypoint: ``position`` (x, y) in the map frame, ``size`` in cells,
    ``cells`` the (N, 2) global (ix, iy) cells of its cluster; ``id`` is its rank in the
    extraction that produced it (largest first)."""

    id: int
    position: tuple[float, float]
    size: int
    cells: IntArray = field(repr=False, compare=False)


def frontier_mask(omap: ObstacleMap) -> BoolArray:
    """Navigable cells 4-adjacent to an unexplored cell (outside the storage = unexplored)."""
    nav = omap.navigable()
    if nav.size == 0:
        return nav
    unexplored = np.pad(~omap.explored, 1, constant_values=True).astype(np.uint8)
    near_unknown = cv2.dilate(unexplored, _CROSS)[1:-1, 1:-1].astype(bool)
    return nav & near_unknown


def reachable_mask(
    omap: ObstacleMap, robot_xy: tuple[float, float], snap_radius: float
) -> BoolArray | None:
    """Navigable cells 8-connected to the robot's cell (snapped to the nearest navigable
    cell within ``snap_radius``); None when the robot is nowhere near navigable space."""
    nav = omap.navigable()
    if nav.size == 0:
        return None
    row, col = omap.world_to_index(np.asarray(robot_xy, dtype=np.float64))
    start = nearest_true(nav, int(row), int(col), math.ceil(snap_radius / omap.resolution))
    if start is None:
        return None
    labels, _ = ndimage.label(nav, structure=np.ones((3, 3), dtype=bool))
    return labels == labels[start]


def dbscan_cells(rows: IntArray, cols: IntArray, eps_cells: float,
                 min_samples: int) -> IntArray:
    """DBSCAN of grid cells (row-major order, as ``np.nonzero`` gives them), exactly as
    scikit-learn's ``DBSCAN(eps, min_samples).fit_predict`` labels their centres: a cell
    is core when ``min_samples`` cells (itself included) lie within ``eps_cells`` cell
    widths, clusters are the components of cores within reach of one another numbered in
    the order of their first core, a border cell takes the lowest-numbered cluster of a
    core in reach, and the rest is noise (-1). Distances are taken between whole cell
    indices, so they are exact: two centres exactly ``eps_cells`` apart are neighbours
    (scikit-learn on metres decides those by rounding). 0.56 ms a frame for the main job's
    ~340 frontier cells, scikit-learn 2.0 ms (same labels on all 221 frames)."""
    n = int(rows.size)
    labels = np.full(n, -1, dtype=np.int64)
    if n == 0:
        return labels
    cells = np.stack([rows, cols], axis=-1).astype(np.float64)
    pairs = cKDTree(cells).query_pairs(eps_cells * (1.0 + 1e-9), output_type="ndarray")
    src = np.concatenate([pairs[:, 0], pairs[:, 1]])
    dst = np.concatenate([pairs[:, 1], pairs[:, 0]])
    core = np.bincount(src, minlength=n) + 1 >= min_samples  # + 1: the cell itself
    core_ids = np.flatnonzero(core)
    if core_ids.size == 0:
        return labels
    linked = core[src] & core[dst]
    graph = coo_matrix((np.ones(int(linked.sum())), (src[linked], dst[linked])), shape=(n, n))
    _, component = connected_components(graph, directed=False)
    found, first = np.unique(component[core_ids], return_index=True)
    number = np.empty(int(component.max()) + 1, dtype=np.int64)
    number[found[np.argsort(first)]] = np.arange(found.size)
    labels[core_ids] = number[component[core_ids]]
    border = ~core[src] & core[dst]
    lowest = np.full(n, np.iinfo(np.int64).max)
    np.minimum.at(lowest, src[border], labels[dst[border]])
    reached = lowest != np.iinfo(np.int64).max
    labels[reached] = lowest[reached]
    return labels


def extract_frontiers(
    omap: ObstacleMap, robot_xy: tuple[float, float], config: FrontierConfig | None = None
) -> list[Frontier]:
    """Frontier waypoints reachable from the robot: one per DBSCAN cluster of frontier
    cells, at the cluster cell nearest the cluster centroid, largest cluster first."""
    cfg = config or FrontierConfig()
    reach = reachable_mask(omap, robot_xy, cfg.start_snap_radius)
    if reach is None:
        return []
    rows, cols = np.nonzero(frontier_mask(omap) & reach)
    if rows.size < cfg.min_cluster_cells:
        return []
    cells = omap.grid.index_to_cell(rows, cols)
    xy = omap.grid.cell_to_world(cells)
    labels = dbscan_cells(rows, cols, cfg.dbscan_eps / omap.resolution, cfg.dbscan_min_samples)
    out: list[tuple[int, FloatArray, IntArray]] = []
    for k in range(int(labels.max()) + 1):
        members = labels == k
        size = int(members.sum())
        if size < cfg.min_cluster_cells:
            continue
        pts = xy[members]
        centroid = pts.mean(axis=0)
        best = int(np.argmin(np.sum((pts - centroid) ** 2, axis=1)))
        out.append((size, pts[best], cells[members]))
    out.sort(key=lambda item: (-item[0], float(item[1][0]), float(item[1][1])))
    return [
        Frontier(i, (float(p[0]), float(p[1])), size, c) for i, (size, p, c) in enumerate(out)
    ]


@dataclass(frozen=True)
class TriedFrontiersConfig:
    """A frontier whose waypoint lies within ``radius`` metres of a tried one is excluded."""

    radius: float = 0.75


class TriedFrontiers:
    """Waypoints already tried in this episode group (never offered again until clear())."""

    def __init__(self, config: TriedFrontiersConfig | None = None) -> None:
        self.config = config or TriedFrontiersConfig()
        self._points: list[tuple[float, float]] = []

    def __len__(self) -> int:
        return len(self._points)

    @property
    def points(self) -> list[tuple[float, float]]:
        """Tried waypoints, oldest first."""
        return list(self._points)

    def add(self, position: tuple[float, float]) -> None:
        """Remember a tried waypoint."""
        if not all(math.isfinite(v) for v in position):
            raise ValueError(f"non-finite frontier position {position}")
        self._points.append((float(position[0]), float(position[1])))

    def is_tried(self, position: tuple[float, float]) -> bool:
        """Whether a waypoint lies within the radius of a tried one."""
        if not self._points:
            return False
        p = np.asarray(self._points)
        d2 = np.sum((p - np.asarray(position)) ** 2, axis=1)
        return bool(np.any(d2 <= self.config.radius**2))

    def filter(self, frontiers: list[Frontier]) -> list[Frontier]:
        """The frontiers not yet tried."""
        return [f for f in frontiers if not self.is_tried(f.position)]

    def clear(self) -> None:
        """Forget every tried frontier (a new episode group)."""
        self._points.clear()


def frontier_positions(frontiers: list[Frontier]) -> NDArray[np.float64]:
    """(N, 2) array of frontier waypoints."""
    return np.array([f.position for f in frontiers], dtype=np.float64).reshape(-1, 2)
