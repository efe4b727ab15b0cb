"""Frontiers of a mapped box room with one doorway; the tried-frontier set."""

from __future__ import annotations

import math

import numpy as np
import pytest

from oval_ros.geometry import CameraIntrinsics
from oval_ros.mapping.frontiers import (
    Frontier,
    TriedFrontiers,
    TriedFrontiersConfig,
    dbscan_cells,
    extract_frontiers,
    frontier_mask,
)
from oval_ros.mapping.obstacle_map import ObstacleMap
from oval_testing.synthetic import box_room, look_around

K = CameraIntrinsics.from_hfov(320, 240, math.radians(79.0))
ROOM = box_room(-1.975, -1.975, 4.0, 1.0)  # doorway in the x = 2.025 wall, |y - 0.025| < 0.5
WALL_X = 2.025


@pytest.fixture(scope="module")
def room_map() -> ObstacleMap:
    m = ObstacleMap()
    look_around(m.integrate, ROOM, K, [(0.01, 0.01), (-1.0, -1.0), (1.0, 1.0), (-1.0, 1.0),
                                       (1.0, -1.0)])
    return m


def test_frontiers_only_beyond_the_doorway(room_map: ObstacleMap) -> None:
    m = room_map
    frontiers = extract_frontiers(m, (0.0, 0.0))
    assert frontiers
    cells = np.vstack([f.cells for f in frontiers])
    xy = m.grid.cell_to_world(cells)
    assert np.all(xy[:, 0] > WALL_X)  # nothing inside the room
    # All of it is reached through the doorway: outside, seen only via the opening.
    for f in frontiers:
        assert f.position[0] > WALL_X
        assert f.size == f.cells.shape[0] >= 8
    # Every frontier cell of the whole map (reachable or not) lies outside the room too.
    rows, cols = np.nonzero(frontier_mask(m))
    assert np.all(m.index_to_world(rows, cols)[:, 0] > WALL_X)


def test_closed_room_has_no_frontier() -> None:
    closed = box_room(-1.975, -1.975, 4.0, 0.0)
    m = ObstacleMap()
    look_around(m.integrate, closed, K, [(0.01, 0.01), (-1.0, -1.0), (1.0, 1.0),
                                         (-1.0, 1.0), (1.0, -1.0)])
    assert extract_frontiers(m, (0.0, 0.0)) == []


def test_waypoints_are_navigable_cells_of_their_cluster(room_map: ObstacleMap) -> None:
    m = room_map
    nav = m.navigable()
    for f in extract_frontiers(m, (0.0, 0.0)):
        r, c = m.world_to_index(np.array(f.position))
        assert nav[r, c]
        cell = m.grid.world_to_cell(np.array(f.position))
        assert (f.cells == cell).all(axis=1).any()


def test_unreachable_robot_gets_no_frontiers(room_map: ObstacleMap) -> None:
    assert extract_frontiers(room_map, (-30.0, -30.0)) == []


def _frontier(i: int, x: float, y: float) -> Frontier:
    return Frontier(i, (x, y), 10, np.zeros((10, 2), dtype=np.int64))


def test_tried_frontiers_never_offered_again() -> None:
    tried = TriedFrontiers(TriedFrontiersConfig(radius=0.5))
    offers = [_frontier(0, 0.0, 0.0), _frontier(1, 3.0, 0.0), _frontier(2, 0.0, 2.0)]
    tried.add((0.2, 0.1))
    assert [f.id for f in tried.filter(offers)] == [1, 2]
    # A frontier that drifted (the map grew) but stays within the radius is still tried.
    assert tried.filter([_frontier(5, 0.45, 0.0), _frontier(6, 0.75, 0.0)])[0].id == 6
    tried.add((3.0, 0.3))
    assert [f.id for f in tried.filter(offers)] == [2]
    assert len(tried) == 2
    tried.clear()
    assert [f.id for f in tried.filter(offers)] == [0, 1, 2]
    with pytest.raises(ValueError):
        tried.add((math.nan, 0.0))


def test_tried_frontier_in_the_loop(room_map: ObstacleMap) -> None:
    tried = TriedFrontiers()
    offered = tried.filter(extract_frontiers(room_map, (0.0, 0.0)))
    for f in offered:
        tried.add(f.position)
    assert tried.filter(extract_frontiers(room_map, (0.0, 0.0))) == []


def frontier_like_cells(rng: np.random.Generator, density: float) -> tuple[np.ndarray, ...]:
    """Thin random curves and scattered specks on a 60 x 80 grid: (rows, cols)."""
    mask = rng.random((60, 80)) < density
    for _ in range(4):
        r, c = int(rng.integers(0, 60)), int(rng.integers(0, 80))
        for _ in range(int(rng.integers(5, 60))):
            mask[r, c] = True
            r = int(np.clip(r + rng.integers(-1, 2), 0, 59))
            c = int(np.clip(c + rng.integers(-1, 2), 0, 79))
    return np.nonzero(mask)


@pytest.mark.parametrize(("eps", "min_samples"), [(0.15, 3), (0.15, 1), (0.1, 4), (0.12, 2),
                                                  (0.25, 6), (0.17, 3), (1.0, 5)])
def test_grid_dbscan_labels_as_scikit_learn_does(eps: float, min_samples: int) -> None:
    from sklearn.cluster import DBSCAN

    rng = np.random.default_rng(int(eps * 100) + min_samples)
    resolution, anchor = 0.05, np.array([-12.35, 7.1])  # a map's cell size and odd origin
    eps_cells = eps / resolution
    for density in (0.004, 0.016, 0.04, 0.1):
        rows, cols = frontier_like_cells(rng, density)
        # On integer cell coordinates every distance is exact: the reference.
        cells = np.stack([cols, rows], axis=-1).astype(np.float64)
        reference = DBSCAN(eps=round(eps_cells, 9), min_samples=min_samples).fit_predict(cells)
        got = dbscan_cells(rows, cols, eps_cells, min_samples)
        np.testing.assert_array_equal(got, reference)
        if abs(eps_cells - round(eps_cells)) > 1e-6:
            # Metres on the cell centres, as the map has them. Where eps is a whole number
            # of cells, pairs exactly eps apart fall either side of it by rounding there.
            xy = (cells + 0.5) * resolution + anchor
            metres = DBSCAN(eps=eps, min_samples=min_samples).fit_predict(xy)
            np.testing.assert_array_equal(got, metres)


def test_grid_dbscan_of_nothing_and_of_specks() -> None:
    none = np.zeros(0, np.int64)
    assert dbscan_cells(none, none, 3.0, 3).size == 0
    specks = np.array([0, 10, 20])
    np.testing.assert_array_equal(dbscan_cells(specks, specks, 3.0, 2), [-1, -1, -1])
