"""Simulator: rendering determinism, metric depth, intrinsics, collisions, action rules."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest

from oval_ros.actions import Action
from oval_ros.geometry import backproject_pixels, camera_pose_matrix, transform_points
from sim_bridge.simulator import Pose, SimConfig, Simulator
from sim_bridge.world import SEG_FLOOR, SEG_NONE, SEG_WALL, World, part_aabb
from sim_bridge.world_generator import generate_world, small_world

SMALL_CFG = SimConfig(width=160, height=120)


@pytest.fixture(scope="module")
def sim() -> Iterator[Simulator]:
    s = Simulator(small_world())
    yield s
    s.close()


def _free_point(s: Simulator, room_index: int) -> tuple[float, float]:
    """The first collision-free grid point of a room, scanning from its centre outwards."""
    room = s.world.rooms[room_index]
    cx, cy = room.center
    for r in np.arange(0.0, 3.0, 0.1):
        for a in np.linspace(0.0, 2 * math.pi, 16, endpoint=False):
            x, y = cx + r * math.cos(a), cy + r * math.sin(a)
            if room.contains(x, y) and not s.collision_check(x, y, room.floor):
                return x, y
    raise AssertionError("room has no free point")


def test_config_refuses_absurd_values() -> None:
    for kwargs in ({"width": 10}, {"height": 5000}, {"near": 0.0}, {"hfov_deg": 0.0},
                   {"depth_min": 6.0}, {"camera_height": 2.0}):
        with pytest.raises(ValueError):
            SimConfig(**kwargs)


def test_same_pose_same_frames_across_instances() -> None:
    w = generate_world(4)
    frames = []
    for _ in range(2):
        with Simulator(w, SMALL_CFG) as s:
            s.reset(*_free_point(s, 0), 0.3, 0)
            frames.append(s.observe())
    a, b = frames
    assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.seg, b.seg)
    assert np.array_equal(a.depth, b.depth)
    with Simulator(generate_world(5), SMALL_CFG) as s:
        s.reset(*_free_point(s, 0), 0.3, 0)
        assert not np.array_equal(s.observe().rgb, a.rgb)


def test_metric_depth_and_backprojection_facing_a_wall(sim: Simulator) -> None:
    # west wall inner surface of the kitchen is x = 0.05; camera 1.5 m away, facing -x
    sim.reset(1.55, 1.8, math.pi)
    obs = sim.observe()
    h, w = obs.depth.shape
    assert (h, w, obs.rgb.shape[2]) == (240, 320, 3)
    assert obs.rgb.dtype == np.uint8 and obs.depth.dtype == np.float32
    assert obs.seg.dtype == np.int32
    assert abs(float(obs.depth[h // 2 - 1, w // 2]) - 1.5) < 1e-3
    assert np.allclose(obs.T_map_optical, camera_pose_matrix(1.55, 1.8, math.pi, 0.88, 0.0))
    rows, cols = np.nonzero((obs.seg == SEG_WALL) & np.isfinite(obs.depth))
    pts = backproject_pixels(cols.astype(float), rows.astype(float),
                             obs.depth[rows, cols].astype(float), obs.intrinsics)
    world_pts = transform_points(obs.T_map_optical, pts)
    assert len(world_pts) > 10000
    assert np.abs(world_pts[:, 0] - 0.05).max() < 0.01
    # the lowest wall row sits on the wall/floor edge (z = 0): within one pixel (< 1 cm)
    bottom = world_pts[rows == rows.max()]
    assert bottom[:, 2].min() > -2e-3 and bottom[:, 2].max() < 0.01


def test_principal_point_makes_floor_points_land_on_the_floor(sim: Simulator) -> None:
    """cy = h/2 - 1 (TinyRenderer's row offset): back-projected floor is at z = 0."""
    sim.reset(3.4, 2.0, math.radians(-90.0), 0, tilt=math.radians(-30.0))
    obs = sim.observe()
    assert obs.intrinsics.cy == obs.depth.shape[0] / 2 - 1
    assert obs.intrinsics.cx == obs.depth.shape[1] / 2
    rows, cols = np.nonzero((obs.seg == SEG_FLOOR) & np.isfinite(obs.depth))
    pts = backproject_pixels(cols.astype(float), rows.astype(float),
                             obs.depth[rows, cols].astype(float), obs.intrinsics)
    world_pts = transform_points(obs.T_map_optical, pts)
    assert len(world_pts) > 5000
    assert np.abs(world_pts[:, 2]).max() < 0.01


def test_depth_codes_follow_rep118(sim: Simulator) -> None:
    sim.reset(0.5, 1.8, math.pi)  # wall 0.45 m ahead: nearer than depth_min
    near = sim.observe()
    h, w = near.depth.shape
    assert near.depth[h // 2, w // 2] == -np.inf
    sim.reset(0.4, 1.8, 0.0)  # through the door, the far living-room wall is ~5.5 m away
    far = sim.observe()
    assert np.isposinf(far.depth[h // 2 - 1, w // 2])
    finite = far.depth[np.isfinite(far.depth)]
    assert finite.min() >= 0.5 and finite.max() <= 5.0


def test_segmentation_shows_the_object_in_view(sim: Simulator) -> None:
    w = sim.world
    sofa = w.objects_of("sofa")[0]
    sim.reset(3.6, sofa.position[1], 0.0)
    seg = sim.observe().seg
    ids, counts = np.unique(seg, return_counts=True)
    visible = dict(zip(ids.tolist(), counts.tolist(), strict=False))
    assert visible.get(sofa.instance_id, 0) > 1000
    known = {o.instance_id for o in w.objects} | {SEG_NONE, SEG_WALL, SEG_FLOOR}
    assert set(visible) <= known
    table = w.objects_of("coffee table")[0]
    assert visible.get(table.instance_id, 0) > 100


def test_actions_turn_tilt_stop_and_forward(sim: Simulator) -> None:
    sim.reset(1.5, 2.0, 0.0)
    assert sim.step(Action.TURN_LEFT) == sim.step(Action.TURN_RIGHT)
    assert sim.pose == Pose(1.5, 2.0, 0.0, 0.0, 0)
    sim.step(Action.TURN_LEFT)
    assert math.isclose(sim.pose.yaw, math.radians(30.0))
    sim.step(Action.TURN_RIGHT)
    for _ in range(3):
        sim.step(Action.LOOK_UP)
    assert math.isclose(sim.pose.tilt, math.radians(30.0))
    for _ in range(5):
        sim.step(Action.LOOK_DOWN)
    assert math.isclose(sim.pose.tilt, math.radians(-60.0))
    before = sim.pose
    assert sim.step(Action.STOP).collided is False and sim.pose == before
    res = sim.step(Action.MOVE_FORWARD)
    assert not res.collided
    assert math.isclose(sim.pose.x, 1.75) and math.isclose(sim.path_length, 0.25)


def test_blocked_forward_reports_collision_and_stays(sim: Simulator) -> None:
    sim.reset(0.40, 1.8, math.pi)  # wall surface 0.35 m ahead, robot radius 0.18
    res = sim.step(Action.MOVE_FORWARD)
    assert res.collided
    assert sim.pose == Pose(0.40, 1.8, math.pi if sim.pose.yaw > 0 else -math.pi, 0.0, 0)
    assert sim.path_length == 0.0


def test_bad_inputs_are_refused_without_state_change() -> None:
    with Simulator(small_world(), SMALL_CFG) as s:
        with pytest.raises(RuntimeError):
            s.step(Action.MOVE_FORWARD)
        with pytest.raises(RuntimeError):
            s.observe()
        s.reset(1.5, 2.0, 0.0)
        s.step(Action.MOVE_FORWARD)
        before, path = s.pose, s.path_length
        fridge = s.world.objects_of("fridge")[0]
        for args in ((20.0, 2.0, 0.0, 0), (1.5, 2.0, 0.0, 3),
                     (fridge.position[0], fridge.position[1], 0.0, 0), (0.06, 2.0, 0.0, 0),
                     (float("nan"), 2.0, 0.0, 0)):
            with pytest.raises(ValueError):
                s.reset(*args)
            assert s.pose == before and s.path_length == path
        with pytest.raises(ValueError):
            s.step(99)
        assert s.pose == before


def _geometric_clearance(world: World, x: float, y: float, floor: int) -> float:
    """Distance from (x, y) to the nearest wall or robot-height object footprint."""
    z0 = world.floor_z(floor)
    best = math.inf
    parts = [w.part for w in world.walls if w.floor == floor]
    parts += [p for o in world.objects if o.floor == floor for p in o.parts
              if part_aabb(p)[0][2] < z0 + 1.22]
    for p in parts:
        if p.shape == "cylinder":
            d = math.hypot(x - p.center[0], y - p.center[1]) - p.half_extents[0]
        else:
            c, s = math.cos(p.yaw), math.sin(p.yaw)
            lx = c * (x - p.center[0]) + s * (y - p.center[1])
            ly = -s * (x - p.center[0]) + c * (y - p.center[1])
            d = math.hypot(max(abs(lx) - p.half_extents[0], 0.0),
                           max(abs(ly) - p.half_extents[1], 0.0))
        best = min(best, d)
    return best


@pytest.mark.parametrize("world_fn", [small_world, lambda: generate_world(4)])
def test_random_walk_never_ends_inside_geometry(world_fn) -> None:  # type: ignore[no-untyped-def]
    world = world_fn()
    rng = np.random.default_rng(0)
    with Simulator(world, SMALL_CFG) as s:
        s.reset(*_free_point(s, 0), 0.0)
        collisions = 0
        for code in rng.choice([1, 1, 1, 2, 3], size=2000):
            collisions += s.step(int(code)).collided
            assert _geometric_clearance(world, s.pose.x, s.pose.y, 0) > 0.18 - 1e-3
        assert collisions > 50  # the walk did bump into things
        # collision_check agrees with geometry wherever the margin is clear
        for _ in range(300):
            px = rng.uniform(*world.floor_bounds(0)[0::2])
            py = rng.uniform(*world.floor_bounds(0)[1::2])
            clear = _geometric_clearance(world, px, py, 0)
            if abs(clear - 0.18) > 0.01:
                assert s.collision_check(px, py, 0) == (clear < 0.18)
