"""Where the robot has looked closely enough to recognise an object (no ROS).

Depth's reach says where the floor and the furniture are (the map's explored layer); it does
not say whether an object standing there would have been named: a detector names an object
once its image is large enough, so a book on a shelf 4 m away is mapped but not searched.
This layer keeps, per map cell, the nearest distance from which the camera saw it (a ray on
the 2-D map from the camera through explored free cells, within the horizontal field of
view, ending on the first obstacle cell, which it sees). A goal of typical size s counts a
cell as searched once that distance is within its recognition range

    r(s) = min(r_max, s · f / sqrt(a_min · W · H)),   f = W / (2 · tan(hfov / 2)),

where a_min is the smallest box, as a fraction of the image, that the detector names
reliably, W x H the image size, hfov the camera's horizontal field of view and r_max the
depth camera's range (f / sqrt(W · H) depends on the field of view and the aspect only,
not on the resolution). ``s`` is the square root of the object's front-view area, from
``oval_ros/data/object_sizes.yaml`` (typical household sizes per lexicon concept).

The layer lives as long as the map (one lifelong group: a floor) and is what the search
falls back on when no frontier and no memory candidate is left (:func:`choose_viewpoint`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml
from numpy.typing import NDArray

from oval_ros.goals.labels import DATA_DIR
from oval_ros.mapping.grid import GrowingGrid
from oval_ros.mapping.obstacle_map import ObstacleMap
from oval_ros.mapping.scoring import CooccurrenceTable, ScoringConfig, semantic_term
from oval_ros.robot import DEFAULT_ROBOT, RobotDescription

DEFAULT_SIZES = DATA_DIR / "object_sizes.yaml"
FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class SearchedConfig:
    """``min_box_fraction``: a_min above; ``max_range``: r_max (m); ``hfov``: the camera's
    horizontal field of view (rad); ``rays``: rays cast per observation across the field of
    view; ``default_size``: s of a goal the size table does not know (m, small on purpose:
    an unknown object is searched for closely); ``camera_yaw``: the camera's heading on the
    base (rad, the robot description's)."""

    min_box_fraction: float = 0.004
    max_range: float = DEFAULT_ROBOT.sensor.depth_max
    hfov: float = DEFAULT_ROBOT.sensor.hfov
    camera_yaw: float = DEFAULT_ROBOT.camera.yaw
    rays: int = 48
    default_size: float = 0.15

    def __post_init__(self) -> None:
        if not 0.0 < self.min_box_fraction < 1.0:
            raise ValueError("min_box_fraction must be within (0, 1)")
        if not (self.max_range > 0.0 and 0.0 < self.hfov < math.pi and self.rays >= 2
                and self.default_size > 0.0):
            raise ValueError("need max_range > 0, 0 < hfov < pi, rays >= 2, default_size > 0")


def searched_config(robot: RobotDescription, min_box_fraction: float) -> SearchedConfig:
    """The layer's geometry from a robot description (range, field of view, heading)."""
    return SearchedConfig(min_box_fraction=min_box_fraction, max_range=robot.sensor.depth_max,
                          hfov=robot.sensor.hfov, camera_yaw=robot.camera.yaw)


def recognition_range(size: float, width: int, height: int, config: SearchedConfig) -> float:
    """r(s) = min(r_max, s · f / sqrt(a_min · W · H)) with f = W / (2 tan(hfov / 2)) (m)."""
    focal = 0.5 * width / math.tan(0.5 * config.hfov)
    return min(config.max_range, size * focal / math.sqrt(config.min_box_fraction * width
                                                           * height))


class ObjectSizes:
    """s per lexicon concept (``oval_ros/data/object_sizes.yaml``), the default otherwise."""

    def __init__(self, sizes: dict[str, float], default: float) -> None:
        bad = {k: v for k, v in sizes.items() if not (isinstance(v, (int, float)) and v > 0)}
        if bad:
            raise ValueError(f"object sizes must be positive metres: {bad}")
        self.sizes = {str(k): float(v) for k, v in sizes.items()}
        self.default = default

    @classmethod
    def load(cls, default: float, path: Path = DEFAULT_SIZES) -> ObjectSizes:
        """Read the table (a mapping concept -> metres under ``sizes``)."""
        with open(path, encoding="utf-8") as f:
            data = yaml.safe_load(f)
        if not isinstance(data, dict) or not isinstance(data.get("sizes"), dict):
            raise ValueError(f"{path}: expected a mapping with a 'sizes' mapping")
        return cls(data["sizes"], default)

    def of(self, goal: str) -> float:
        """s of the goal (its resolved concept term), the default when unknown."""
        return self.sizes.get(goal, self.default)


class SearchedArea:
    """Per cell, the nearest distance the camera saw it from (+inf: never), on a grid of
    its own with the map's resolution (created with the first observation)."""

    def __init__(self, config: SearchedConfig | None = None) -> None:
        self.config = config or SearchedConfig()
        self._grid: GrowingGrid | None = None
        half = 0.5 * self.config.hfov
        self._angles = self.config.camera_yaw + np.linspace(-half, half, self.config.rays)

    def clear(self) -> None:
        """Forget everything (with the map: a new group)."""
        if self._grid is not None:
            self._grid.reset()

    def _grid_for(self, omap: ObstacleMap) -> GrowingGrid:
        if self._grid is None or self._grid.resolution != omap.resolution:
            self._grid = GrowingGrid({"seen_at": (np.float32, np.inf)}, omap.resolution,
                                     (0.0, 0.0), 2.0, omap.config.max_extent)
        return self._grid

    def observe(self, x: float, y: float, yaw: float, omap: ObstacleMap) -> None:
        """Rays from the camera of the base at (x, y) heading ``yaw`` over ``omap``: every
        cell a ray
        reaches through explored free cells (and the obstacle cell it ends on) within
        r_max keeps the smaller of its distance and what it held."""
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(yaw)):
            return
        grid = self._grid_for(omap)
        res = omap.resolution
        dist = np.arange(0.5 * res, self.config.max_range, 0.5 * res)
        heading = yaw + self._angles
        px = x + np.cos(heading)[:, None] * dist[None, :]
        py = y + np.sin(heading)[:, None] * dist[None, :]
        rows, cols = omap.world_to_index(np.stack([px, py], axis=-1))
        h, w = omap.obstacle.shape
        inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
        r, c = np.where(inside, rows, 0), np.where(inside, cols, 0)
        explored = inside & omap.explored[r, c] if h and w else inside & False
        obstacle = explored & omap.obstacle[r, c] if h and w else explored
        # A ray sees up to and including its first obstacle cell, and never past the first
        # cell depth did not reach.
        blocked = np.cumsum(obstacle | ~explored, axis=1)
        seen = explored & ((blocked == 0) | ((blocked == 1) & obstacle))
        if not seen.any():
            return
        points = np.stack([px[seen], py[seen]], axis=-1)
        grid.ensure_points(points)
        gr, gc = grid.cell_to_index(grid.world_to_cell(points))
        layer = grid.layers["seen_at"]
        np.minimum.at(layer, (gr, gc), np.broadcast_to(dist, seen.shape)[seen]
                      .astype(np.float32))

    def seen_at(self, omap: ObstacleMap) -> FloatArray:
        """The layer on ``omap``'s array (rows = iy), +inf where never seen."""
        h, w = omap.obstacle.shape
        out = np.full((h, w), np.inf)
        if self._grid is None or not h or not w:
            return out
        rows, cols = np.mgrid[0:h, 0:w]
        centres = omap.index_to_world(rows.ravel(), cols.ravel())
        gr, gc = self._grid.cell_to_index(self._grid.world_to_cell(centres))
        gh, gw = self._grid.shape
        ok = (gr >= 0) & (gr < gh) & (gc >= 0) & (gc < gw)
        flat = out.reshape(-1)
        flat[ok] = self._grid.layers["seen_at"][gr[ok], gc[ok]]
        return out

    def unsearched(self, omap: ObstacleMap, reach: float) -> BoolArray:
        """Cells where an object could stand that no view came within ``reach`` of: explored
        free cells, and obstacle cells next to one (the inside of furniture, which no ray
        can reach on a 2-D map, is left out)."""
        if omap.obstacle.size == 0:
            return np.zeros(omap.obstacle.shape, dtype=bool)
        free = omap.explored & ~omap.obstacle
        rim = omap.obstacle & cv2.dilate(free.astype(np.uint8), np.ones((3, 3), np.uint8)
                                         ).astype(bool)
        return (free | rim) & (self.seen_at(omap) > reach)


@dataclass(frozen=True)
class Viewpoint:
    """A place to look around from: position, the unsearched cells it would see (within
    reach, occlusion ignored) and its score."""

    xy: tuple[float, float]
    gain: int
    score: float


@dataclass(frozen=True)
class ViewpointConfig:
    """``spacing``: viewpoints are drawn on a lattice this coarse (m); ``min_gain``: fewer
    unsearched cells in reach than this is not worth a trip; ``path_scale``: metres of path
    that cost as much as a view of the most unsearched cells; ``visited_radius``: a
    viewpoint this close to one already used this goal is not chosen again (occluded cells
    stay unsearched from there)."""

    spacing: float = 0.5
    min_gain: int = 6
    path_scale: float = 10.0
    visited_radius: float = 1.0


def viewpoint_gain(unsearched: BoolArray, reach_cells: float) -> NDArray[np.int64]:
    """Per cell, how many unsearched cells lie within ``reach_cells`` of it (a disk sum)."""
    k = max(1, math.ceil(reach_cells))
    yy, xx = np.mgrid[-k:k + 1, -k:k + 1]
    disk = ((xx * xx + yy * yy) <= reach_cells * reach_cells).astype(np.float32)
    summed = cv2.filter2D(unsearched.astype(np.float32), -1, disk,
                          borderType=cv2.BORDER_CONSTANT)
    return np.rint(summed).astype(np.int64)


def choose_viewpoint(
    omap: ObstacleMap,
    unsearched: BoolArray,
    reach: float,
    path_length: FloatArray,
    objects: list[tuple[tuple[float, float], str]],
    goal: str,
    table: CooccurrenceTable,
    scoring: ScoringConfig,
    visited: list[tuple[float, float]],
    config: ViewpointConfig,
) -> Viewpoint | None:
    """The reachable navigable lattice cell with the best

        score(v) = G(v) / G_max + o_s(v) − L(v) / path_scale,

    G(v): unsearched cells within ``reach`` of v; o_s: the paper's semantic term (how much
    what the memory holds near v co-occurs with the goal); L(v): path length there
    (``path_length``: per map cell, +inf where unreachable). None when no viewpoint sees
    at least ``min_gain`` unsearched cells."""
    gain = viewpoint_gain(unsearched, reach / omap.resolution)
    step = max(1, round(config.spacing / omap.resolution))
    lattice = np.zeros_like(unsearched)
    lattice[::step, ::step] = True
    ok = lattice & omap.navigable() & np.isfinite(path_length) & (gain >= config.min_gain)
    rows, cols = np.nonzero(ok)
    if rows.size == 0:
        return None
    xy = omap.index_to_world(rows, cols)
    if visited:
        near = np.linalg.norm(xy[:, None, :] - np.asarray(visited)[None, :, :], axis=2)
        keep = near.min(axis=1) > config.visited_radius
        rows, cols, xy = rows[keep], cols[keep], xy[keep]
        if rows.size == 0:
            return None
    g = gain[rows, cols].astype(np.float64)
    score = g / g.max() - path_length[rows, cols] / config.path_scale
    if scoring.use_semantic and objects:
        xk = np.array([o[0] for o in objects], dtype=np.float64)
        pk = np.array([table.probability(goal, o[1]) for o in objects])
        score = score + semantic_term(xy, xk, pk, scoring)
    i = int(np.argmax(score))  # ties: the first in row-major order
    return Viewpoint((float(xy[i, 0]), float(xy[i, 1])), int(g[i]), float(score[i]))
