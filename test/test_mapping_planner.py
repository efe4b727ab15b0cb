"""Grid planner against analytic geodesics; the discrete-action path follower."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from oval_ros.actions import FORWARD_STEP_M, TURN_ANGLE_RAD, Action
from oval_ros.geometry import CameraIntrinsics
from oval_ros.mapping.follower import FollowerConfig, FollowStatus, PathFollower
from oval_ros.mapping.obstacle_map import ObstacleMap, OccupancyExport
from oval_ros.mapping.planner import (
    PlannerConfig,
    UnknownMode,
    distance_field,
    nearest_reachable_cell,
    path_length,
    plan_path,
)
from oval_testing.synthetic import Wall, box_room, look_around

RES = 0.05


def _map(size_cells: int, walls: list[tuple[slice, slice]], explored: bool = True
         ) -> ObstacleMap:
    data = np.full((size_cells, size_cells), 0 if explored else -1, dtype=np.int8)
    for rows, cols in walls:
        data[rows, cols] = 100
    return ObstacleMap.from_occupancy(OccupancyExport(data, (0.0, 0.0), RES))


def _around_disk(a: np.ndarray, b: np.ndarray, c: np.ndarray, r: float) -> float:
    """Shortest path from a to b wrapping a disk (centre c, radius r) on the far side from
    the wall behind it, i.e. through the reflex angle 2π − ∠acb: tangent, arc, tangent."""
    da, db = np.linalg.norm(a - c), np.linalg.norm(b - c)
    va, vb = (a - c) / da, (b - c) / db
    angle = 2.0 * math.pi - math.acos(float(np.clip(va @ vb, -1.0, 1.0)))
    arc = angle - math.acos(r / da) - math.acos(r / db)
    return math.sqrt(da * da - r * r) + math.sqrt(db * db - r * r) + r * max(arc, 0.0)


def test_l_wall_path_matches_geodesic() -> None:
    # Vertical wall x = 5.025 (cell column 100) from y = 2.0 up to 8.0, then along y = 8.
    m = _map(200, [(slice(40, 161), slice(100, 101)), (slice(160, 161), slice(100, 161))])
    start, goal = np.array([3.5, 5.0]), np.array([6.6, 6.0])
    path = plan_path(m, tuple(start), tuple(goal))
    assert path is not None
    corner = np.array([5.025, 2.025])
    r = 0.18 + 0.5 * RES  # inflation: robot radius plus half a cell
    truth = _around_disk(start, goal, corner, r)
    assert abs(path.length - truth) / truth < 0.05
    assert path.length == pytest.approx(path_length(path.points))
    np.testing.assert_allclose(path.points[0], start)
    np.testing.assert_allclose(path.points[-1], goal)
    # The path keeps clear of the inflated wall everywhere.
    nav = m.navigable()
    seg = np.concatenate([np.linspace(p, q, 50) for p, q in zip(path.points[:-1],
                                                                 path.points[1:], strict=True)])
    rows, cols = m.world_to_index(seg)
    assert nav[rows, cols].all()


def _samples(path_points: np.ndarray) -> np.ndarray:
    return np.concatenate([np.linspace(p, q, 50) for p, q in itertools.pairwise(path_points)])


def test_a_soft_clearance_keeps_the_path_off_a_corner_and_still_passes_a_narrow_door() -> None:
    # The L wall's free end at (5.025, 2.025): without clearance the path grazes the
    # inflated corner; with 0.1 m it keeps that much more where the room allows.
    m = _map(200, [(slice(40, 161), slice(100, 101)), (slice(160, 161), slice(100, 161))])
    corner = np.array([5.025, 2.025])
    r = 0.18 + 0.5 * RES
    gaps = {}
    for clearance in (0.0, 0.1):
        path = plan_path(m, (3.5, 5.0), (6.6, 6.0), PlannerConfig(clearance=clearance))
        assert path is not None
        gaps[clearance] = float(np.hypot(*(_samples(path.points) - corner).T).min())
    assert gaps[0.0] < r + RES
    assert gaps[0.1] >= r + 0.1 - RES
    # A door 0.5 m wide (room for the 0.23 m inflation either side, not for 0.1 m more):
    # the path goes through it, a dear band being a cost, not a wall.
    door = _map(100, [(slice(50, 51), slice(0, 45)), (slice(50, 51), slice(55, 100))])
    path = plan_path(door, (2.5, 1.0), (2.5, 4.0), PlannerConfig(clearance=0.1))
    assert path is not None and path.length < 3.2
    rows, cols = door.world_to_index(_samples(path.points))
    assert door.navigable()[rows, cols].all()


def test_straight_line_and_distance_field() -> None:
    m = _map(100, [])
    path = plan_path(m, (1.0, 1.0), (4.0, 3.0))
    assert path is not None
    assert path.length == pytest.approx(math.hypot(3.0, 2.0), rel=1e-6)
    field = distance_field(m, (1.0, 1.0))
    assert field is not None
    d = field.at([[1.0, 1.0], [3.025, 1.025], [-5.0, 0.0]])
    assert d[0] == 0.0 and d[1] == pytest.approx(2.0, abs=RES) and math.isinf(d[2])


def test_unknown_cell_modes() -> None:
    # Explored corridor band y < 1 and y > 4, unknown in between; a wall closes x = 2.5
    # except through the unknown middle.
    data = np.zeros((100, 100), dtype=np.int8)
    data[20:80, :] = -1
    data[:20, 50] = 100
    data[80:, 50] = 100
    m = ObstacleMap.from_occupancy(OccupancyExport(data, (0.0, 0.0), RES))
    start, goal = (1.0, 0.5), (4.0, 0.5)
    assert plan_path(m, start, goal, PlannerConfig(unknown=UnknownMode.BLOCKED)) is None
    free = plan_path(m, start, goal, PlannerConfig(unknown=UnknownMode.FREE))
    costly = plan_path(m, start, goal, PlannerConfig(unknown=UnknownMode.COSTLY))
    assert free is not None and costly is not None
    assert free.length < 3.8
    # Costly unknown: the detour hugs the explored band as long as it can.
    assert costly.length >= free.length - 1e-9


def test_goal_inside_obstacle_goes_to_region() -> None:
    m = _map(100, [(slice(48, 53), slice(48, 53))])  # a 25 cm box around (2.5, 2.5)
    path = plan_path(m, (0.5, 2.5), (2.525, 2.525), goal_radius=0.5)
    assert path is not None
    end = path.points[-1]
    assert math.hypot(end[0] - 2.525, end[1] - 2.525) <= 0.5
    assert end[0] < 2.5  # the near side
    # The exact goal is blocked: found only by snapping it to the nearest passable cell.
    assert plan_path(m, (0.5, 2.5), (2.525, 2.525), PlannerConfig(snap_radius=0.1)) is None
    snapped = plan_path(m, (0.5, 2.5), (2.525, 2.525))
    assert snapped is not None
    assert 0.3 < math.hypot(*(snapped.points[-1] - 2.525)) < 0.5
    near = nearest_reachable_cell(m, (2.525, 2.525), (0.5, 2.5), radius=1.0)
    assert near is not None
    d = math.hypot(near[0] - 2.525, near[1] - 2.525)
    assert 0.3 < d < 0.45  # just outside the inflated box (half width 0.125 + 0.205)


def _blocked(x: float, y: float, walls: list[Wall], radius: float = 0.18) -> bool:
    for w in walls:
        a, b, p = np.array([w.x0, w.y0]), np.array([w.x1, w.y1]), np.array([x, y])
        t = np.clip((p - a) @ (b - a) / max((b - a) @ (b - a), 1e-12), 0.0, 1.0)
        if np.linalg.norm(p - (a + t * (b - a))) < radius:
            return True
    return False


def _drive(follower: PathFollower, m: ObstacleMap, walls: list[Wall],
           pose: tuple[float, float, float], goal: tuple[float, float], steps: int
           ) -> tuple[tuple[float, float, float], int, int]:
    x, y, yaw = pose
    blocked = 0
    for k in range(steps):
        a = follower.next_action((x, y, yaw), m, goal)
        if a is None:
            return (x, y, yaw), k, blocked
        if a is Action.TURN_LEFT:
            yaw += TURN_ANGLE_RAD
        elif a is Action.TURN_RIGHT:
            yaw -= TURN_ANGLE_RAD
        elif a is Action.MOVE_FORWARD:
            nx, ny = x + FORWARD_STEP_M * math.cos(yaw), y + FORWARD_STEP_M * math.sin(yaw)
            if _blocked(nx, ny, walls):
                blocked += 1
                follower.notify_blocked((x, y, yaw), m)
            else:
                x, y = nx, ny
    return (x, y, yaw), steps, blocked


def test_follower_drives_out_of_the_room_through_the_doorway() -> None:
    room = box_room(-1.975, -1.975, 4.0, 1.0)
    m = ObstacleMap()
    k = CameraIntrinsics.from_hfov(320, 240, math.radians(79.0))
    look_around(m.integrate, room, k, [(0.01, 0.01), (-1.0, -1.0), (1.0, 1.0)])
    f = PathFollower()
    goal = (3.0, 0.0)
    (x, y, _), steps, blocked = _drive(f, m, room, (-1.0, -1.0, math.pi / 2), goal, 200)
    assert f.status is FollowStatus.ARRIVED
    assert math.hypot(x - goal[0], y - goal[1]) <= FollowerConfig().goal_tolerance
    assert blocked == 0 and steps < 60


def test_follower_replans_around_an_unmapped_wall() -> None:
    m = _map(120, [])  # the map believes the area is empty
    hidden = [Wall(3.0, 1.0, 3.0, 5.0)]
    f = PathFollower()
    goal = (5.0, 3.0)
    (x, y, _), _, blocked = _drive(f, m, hidden, (1.0, 3.0, 0.0), goal, 400)
    assert f.status is FollowStatus.ARRIVED
    assert math.hypot(x - goal[0], y - goal[1]) <= FollowerConfig().goal_tolerance
    assert blocked >= 1 and f.replans >= 2


def test_follower_reports_unreachable() -> None:
    m = _map(100, [(slice(None), slice(50, 51))])  # a wall cuts the map in two
    f = PathFollower()
    assert f.next_action((1.0, 2.5, 0.0), m, (4.0, 2.5)) is None
    assert f.status is FollowStatus.UNREACHABLE
