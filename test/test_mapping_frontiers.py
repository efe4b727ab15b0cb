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
