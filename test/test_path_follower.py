"""Regulated pure pursuit on the noisy, latent base model (no ROS)."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
import pytest
from numpy.typing import NDArray

from oval_ros.base import Box, CorridorConfig, DiffDriveConfig, DiffDriveModel, render_depth
from oval_ros.base.clearance import forward_clearance
from oval_ros.base.controller import Pose2D
from oval_ros.base.path_follower import FollowCommand, FollowState, PurePursuit, PursuitConfig
from oval_ros.robot import DEFAULT_ROBOT

CFG = PursuitConfig()
PERIOD = 0.05  # s: the node's default control rate, 20 Hz
LATENT = DiffDriveConfig(latency_ticks=3, time_constant=0.12, velocity_noise=0.05,
                         scale_error_std=0.05, curvature_std=0.2)
INTR = DEFAULT_ROBOT.sensor.intrinsics()
CORRIDOR = replace(CorridorConfig(), stride=4)
L_PATH = np.array([[0.0, 0.0], [1.5, 0.0], [1.5, 1.5]])
ARC = np.array([[math.sin(a), 1.0 - math.cos(a)] for a in np.linspace(0.0, math.pi, 40)])


@dataclass
class Run:
    commands: list[FollowCommand] = field(default_factory=list)
    poses: list[Pose2D] = field(default_factory=list)
    times: list[float] = field(default_factory=list)

    @property
    def final(self) -> FollowCommand:
        return self.commands[-1]


def drive(
    follower: PurePursuit,
    model: DiffDriveModel,
    now: float = 0.0,
    horizon: float = 40.0,
    clearance: Callable[[Pose2D], float] | None = None,
    until: Callable[[Run], bool] | None = None,
    run: Run | None = None,
) -> Run:
    """Update at the control rate until the goal ends (or ``until`` holds)."""
    run = run or Run()
    end = now + horizon
    while now < end:
        gap = clearance(model.pose) if clearance else math.inf
        command = follower.update(model.pose, gap, now)
        run.commands.append(command)
        run.poses.append(model.pose)
        run.times.append(now)
        if command.state.terminal or (until is not None and until(run)):
            break
        model.step(command.vx, command.wz, PERIOD)
        now += PERIOD
    return run


def cross_track(path: NDArray[np.float64], pose: Pose2D) -> float:
    """Distance from the pose to the polyline."""
    p = np.array([pose.x, pose.y])
    best = math.inf
    for a, b in itertools.pairwise(path):
        t = min(max(float(np.dot(p - a, b - a) / np.dot(b - a, b - a)), 0.0), 1.0)
        best = min(best, float(np.linalg.norm(a + t * (b - a) - p)))
    return best


def assert_within_limits(run: Run, cfg: PursuitConfig = CFG) -> None:
    """Every command within the speed limits, every change within accel * dt."""
    tol = 1e-9
    previous = FollowCommand(0.0, 0.0, FollowState.IDLE)
    for command in run.commands:
        assert abs(command.vx) <= cfg.max_linear_speed + tol, command
        assert abs(command.wz) <= cfg.max_angular_speed + tol, command
        assert abs(command.vx - previous.vx) <= cfg.linear_accel * PERIOD + tol, command
        assert abs(command.wz - previous.wz) <= cfg.angular_accel * PERIOD + tol, command
        previous = command


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize(("name", "path"), [("L", L_PATH), ("arc", ARC)])
def test_tracks_the_path_and_ends_within_goal_tolerance(
    name: str, path: NDArray[np.float64], seed: int
) -> None:
    follower = PurePursuit()
    model = DiffDriveModel(LATENT, Pose2D(0.0, 0.0, 0.0), seed=seed)
    follower.start(path, 0.0, 0.0)
    run = drive(follower, model)
    assert run.final.state is FollowState.ARRIVED, run.final
    assert (run.final.vx, run.final.wz) == (0.0, 0.0)
    worst = max(cross_track(path, p) for p in run.poses)
    assert worst < 0.1, (name, worst)
    end = model.pose
    assert math.hypot(end.x - path[-1, 0], end.y - path[-1, 1]) <= CFG.goal_tolerance
    assert max(abs(c.vx) for c in run.commands) == pytest.approx(CFG.max_linear_speed)
    assert follower.distance_travelled > 0.9 * float(
        np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))
    assert_within_limits(run)


def test_never_exceeds_the_limits_of_a_quick_robot() -> None:
    """Limits other than the defaults are obeyed too (a start behind the robot: it turns
    in place first)."""
    cfg = PursuitConfig(max_linear_speed=0.8, max_angular_speed=3.0, linear_accel=4.0,
                         angular_accel=15.0)
    follower = PurePursuit(cfg)
    model = DiffDriveModel(LATENT, Pose2D(0.0, 0.0, math.pi), seed=3)
    follower.start(L_PATH, 0.0, 0.0)
    run = drive(follower, model)
    assert run.final.state is FollowState.ARRIVED, run.final
    assert any(abs(c.vx) < 1e-9 and abs(c.wz) > 1.0 for c in run.commands[:20])
    assert_within_limits(run, cfg)


def test_decelerates_and_stops_before_a_box() -> None:
    """A wall 2 m ahead across a 4 m path, seen through the depth camera: the base slows,
    stops short of it without touching, and ends BLOCKED."""
    wall_x = 2.0
    follower = PurePursuit()
    model = DiffDriveModel(LATENT, Pose2D(0.0, 0.0, 0.0), seed=1)

    def sensed(pose: Pose2D) -> float:
        # The wall in the base frame; the heading stays within a few degrees of 0, and
        # the wall is wide, so the box stays axis-aligned enough.
        box = Box((wall_x - pose.x, -2.0 - pose.y, 0.0), (wall_x + 0.2 - pose.x,
                                                          2.0 - pose.y, 1.2))
        depth = render_depth(INTR, DEFAULT_ROBOT.camera.height, 0.0, [box])
        return forward_clearance(depth, INTR, CORRIDOR)

    follower.start(np.array([[0.0, 0.0], [4.0, 0.0]]), 0.0, 0.0)
    run = drive(follower, model, clearance=sensed)
    assert run.final.state is FollowState.BLOCKED, run.final
    assert "obstacle" in run.final.message
    assert (run.final.vx, run.final.wz) == (0.0, 0.0)
    for _ in range(40):  # latent commands and lag play out
        model.step(0.0, 0.0, PERIOD)
    gap = wall_x - model.pose.x - DEFAULT_ROBOT.radius
    assert 0.15 < gap < CFG.safety_distance + 0.05, gap
    speeds = [c.vx for c in run.commands]
    top = int(np.argmax(speeds))
    assert speeds[top] == pytest.approx(CFG.max_linear_speed)
    assert all(b <= a + 1e-9 for a, b in itertools.pairwise(speeds[top:]))
    assert_within_limits(run)


def test_preemption_keeps_moving_and_ends_at_the_new_path() -> None:
    follower = PurePursuit()
    model = DiffDriveModel(LATENT, Pose2D(0.0, 0.0, 0.0), seed=2)
    follower.start(np.array([[0.0, 0.0], [3.0, 0.0]]), 0.0, 0.0)
    first = drive(follower, model, until=lambda r: r.poses[-1].x > 1.0)
    assert first.final.state is FollowState.FOLLOWING
    moving = first.final.vx
    assert moving > 0.2
    now = first.times[-1]
    model.step(first.final.vx, first.final.wz, PERIOD)
    new = np.array([[model.pose.x, model.pose.y], [2.0, 0.3], [2.5, 1.0]])
    follower.start(new, 0.0, now + PERIOD)
    second = drive(follower, model, now=now + PERIOD)
    assert second.final.state is FollowState.ARRIVED, second.final
    # The speed carried over (it only slows for the new path's curvature): no stop.
    assert second.commands[0].vx >= moving - CFG.linear_accel * PERIOD - 1e-9
    assert min(c.vx for c in second.commands[:20]) > 0.1
    end = model.pose
    assert math.hypot(end.x - 2.5, end.y - 1.0) <= CFG.goal_tolerance
    assert_within_limits(Run(first.commands + second.commands))


@pytest.mark.parametrize("spin", [2.0 * math.pi, -math.pi / 2.0])
def test_spin_in_place_turns_the_angle(spin: float) -> None:
    follower = PurePursuit()
    model = DiffDriveModel(LATENT, Pose2D(0.5, -0.5, 3.0), seed=4)
    follower.start(np.zeros((0, 2)), spin, 0.0)
    assert follower.state is FollowState.SPINNING
    run = drive(follower, model)
    assert run.final.state is FollowState.ARRIVED, run.final
    assert follower.spun == pytest.approx(spin, abs=CFG.yaw_tolerance)
    for _ in range(40):
        model.step(0.0, 0.0, PERIOD)
    turned = follower.spun + math.remainder(model.pose.yaw - run.poses[-1].yaw, 2 * math.pi)
    assert turned == pytest.approx(spin, abs=2.0 * CFG.yaw_tolerance)
    assert math.hypot(model.pose.x - 0.5, model.pose.y + 0.5) < 0.05
    assert_within_limits(run)


def test_a_spin_speed_caps_the_turn() -> None:
    follower = PurePursuit()
    model = DiffDriveModel(LATENT, seed=0)
    follower.start(np.zeros((0, 2)), math.pi, 0.0, spin_speed=0.5)
    run = drive(follower, model)
    assert run.final.state is FollowState.ARRIVED
    assert max(abs(c.wz) for c in run.commands) == pytest.approx(0.5)
    assert abs(follower.spun - math.pi) <= CFG.yaw_tolerance + 0.05
    with pytest.raises(ValueError, match="spin_speed"):
        follower.start(np.zeros((0, 2)), 1.0, 0.0, spin_speed=-1.0)


def test_path_then_spin_turns_after_the_end() -> None:
    follower = PurePursuit()
    model = DiffDriveModel(LATENT, seed=6)
    follower.start(np.array([[0.0, 0.0], [1.0, 0.0]]), math.pi, 0.0)
    run = drive(follower, model)
    assert run.final.state is FollowState.ARRIVED, run.final
    assert FollowState.SPINNING in {c.state for c in run.commands}
    assert follower.spun == pytest.approx(math.pi, abs=CFG.yaw_tolerance)
    assert_within_limits(run)


def test_cancel_gives_zero_at_once() -> None:
    follower = PurePursuit()
    model = DiffDriveModel(LATENT, seed=0)
    follower.start(np.array([[0.0, 0.0], [3.0, 0.0]]), 0.0, 0.0)
    run = drive(follower, model, until=lambda r: r.commands[-1].vx > 0.2)
    command = follower.cancel()
    assert command == FollowCommand(0.0, 0.0, FollowState.CANCELED, "canceled")
    after = follower.update(model.pose, math.inf, run.times[-1] + PERIOD)
    assert (after.vx, after.wz, after.state) == (0.0, 0.0, FollowState.CANCELED)


def test_timeout_and_stall_end_with_zero() -> None:
    follower = PurePursuit(PursuitConfig(goal_timeout=1.0))
    follower.start(np.array([[0.0, 0.0], [3.0, 0.0]]), 0.0, 0.0)
    run = drive(follower, DiffDriveModel(LATENT, seed=0))
    assert run.final.state is FollowState.TIMEOUT and (run.final.vx, run.final.wz) == (0, 0)
    assert run.times[-1] == pytest.approx(1.0 + PERIOD, abs=PERIOD)

    class Stuck(DiffDriveModel):
        def step(self, vx: float, wz: float, dt: float) -> Pose2D:
            return self.pose

    follower = PurePursuit()
    follower.start(np.array([[0.0, 0.0], [3.0, 0.0]]), 0.0, 0.0)
    run = drive(follower, Stuck(LATENT))
    assert run.final.state is FollowState.BLOCKED and "no progress" in run.final.message
    assert (run.final.vx, run.final.wz) == (0.0, 0.0)


@pytest.mark.parametrize("bad", [math.nan, -math.inf])
def test_unknown_clearance_stops_forward_motion(bad: float) -> None:
    """NaN or -inf clearance counts as no clearance: the base does not drive forward and
    ends BLOCKED after blocked_time."""
    follower = PurePursuit()
    follower.start(np.array([[0.0, 0.0], [2.0, 0.0]]), 0.0, 0.0)
    run = drive(follower, DiffDriveModel(LATENT, seed=0), clearance=lambda _: bad)
    assert all(c.vx == 0.0 for c in run.commands)
    assert run.final.state is FollowState.BLOCKED
    assert follower.clearance == 0.0


def test_blocked_ahead_with_the_path_bending_away_turns_to_it_and_drives_on() -> None:
    """Stopped before a counter (clearance 0 straight ahead) with a path leaving at ~40°
    to the left: not BLOCKED, the base turns in place to the path and follows it."""
    follower = PurePursuit()
    model = DiffDriveModel(LATENT, Pose2D(0.0, 0.0, 0.0), seed=2)
    follower.start(np.array([[0.0, 0.0], [2.0, 1.7]]), 0.0, 0.0)
    run = drive(follower, model, clearance=lambda p: 0.0 if abs(p.yaw) < math.radians(20)
                else math.inf)
    assert run.final.state is FollowState.ARRIVED, run.final
    assert math.hypot(model.pose.x - 2.0, model.pose.y - 1.7) < 0.3
    assert all(c.vx == 0.0 for c, p in zip(run.commands, run.poses, strict=True)
               if abs(p.yaw) < math.radians(20))


def test_turning_and_pushing_against_a_jamb_beside_the_corridor_ends_blocked() -> None:
    """Pressed against something the forward corridor does not see, the base can still
    turn: turning resets the stall timer, but not getting anywhere along the path ends the
    goal BLOCKED all the same, also across the agent's new paths."""

    class Jammed(DiffDriveModel):
        def step(self, vx: float, wz: float, dt: float) -> Pose2D:
            moved = super().step(vx, wz, dt)
            self.pose = Pose2D(0.0, 0.0, moved.yaw)  # turns, never leaves the spot
            return self.pose

    follower = PurePursuit()
    model = Jammed(LATENT, seed=0)
    now, ended = 0.0, None
    for k in range(400):
        if k % 40 == 0:  # turning to each new path resets the stall timer
            follower.start(np.array([[0.0, 0.0], [1.0, 0.8 * (-1) ** (k // 40)]]), 0.0, now)
        command = follower.update(model.pose, math.inf, now)
        model.step(command.vx, command.wz, PERIOD)
        now += PERIOD
        if command.state.terminal:
            ended = command
            break
    assert ended is not None and ended.state is FollowState.BLOCKED, ended
    assert "without getting" in ended.message
    assert now <= CFG.stall_time + math.pi / CFG.max_angular_speed + 1.0


def test_goals_replacing_each_other_before_an_obstacle_still_end_blocked() -> None:
    """An agent that sends a new path at every frame while the base stands before an
    obstacle must still hear BLOCKED: the blocked time is the base's, not the goal's."""
    follower = PurePursuit()
    model = DiffDriveModel(LATENT, seed=0)
    now, ended = 0.0, None
    for k in range(100):  # a new goal every 0.2 s, each a little different
        if k % 4 == 0:
            follower.start(np.array([[0.0, 0.0], [2.0, 0.01 * k]]), 0.0, now)
        command = follower.update(model.pose, 0.0, now)
        model.step(command.vx, command.wz, PERIOD)
        now += PERIOD
        if command.state.terminal:
            ended = command
            break
    assert ended is not None and ended.state is FollowState.BLOCKED
    assert now <= CFG.blocked_time + 0.5
    # A goal after the end starts afresh: it is not BLOCKED at once.
    follower.start(np.array([[0.0, 0.0], [2.0, 0.0]]), 0.0, now)
    assert follower.update(model.pose, math.inf, now).state is FollowState.FOLLOWING


@pytest.mark.parametrize("bad", [Pose2D(math.nan, 0.0, 0.0), Pose2D(0.0, math.inf, 0.0),
                                 Pose2D(0.0, 0.0, math.nan)])
def test_non_finite_pose_is_refused(bad: Pose2D) -> None:
    follower = PurePursuit()
    follower.start(np.array([[0.0, 0.0], [2.0, 0.0]]), 0.0, 0.0)
    with pytest.raises(ValueError, match="non-finite pose"):
        follower.update(bad, math.inf, 0.05)


@pytest.mark.parametrize("points", [np.zeros((3, 3)), np.array([[0.0, math.nan]]),
                                    np.zeros(4)])
def test_malformed_paths_are_refused_and_leave_the_goal_running(
    points: NDArray[np.float64]
) -> None:
    follower = PurePursuit()
    follower.start(np.array([[0.0, 0.0], [2.0, 0.0]]), 0.0, 0.0)
    with pytest.raises(ValueError):
        follower.start(points, 0.0, 0.1)
    assert follower.state is FollowState.FOLLOWING
    with pytest.raises(ValueError):
        follower.start(np.zeros((0, 2)), math.inf, 0.1)


def test_an_empty_path_without_spin_arrives_at_once() -> None:
    follower = PurePursuit()
    follower.start(np.zeros((0, 2)), 0.0, 0.0)
    command = follower.update(Pose2D(0.0, 0.0, 0.0), math.inf, 0.0)
    assert command.state is FollowState.ARRIVED and (command.vx, command.wz) == (0.0, 0.0)


@pytest.mark.parametrize(("name", "value"), [("lookahead_time", 0.0),
                                             ("max_linear_speed", math.nan),
                                             ("goal_timeout", -1.0),
                                             ("min_lookahead", 2.0),
                                             ("rotate_threshold", 4.0)])
def test_config_validation(name: str, value: float) -> None:
    with pytest.raises(ValueError):
        PursuitConfig(**{name: value})


def test_limits_default_to_the_robot_description() -> None:
    limits = DEFAULT_ROBOT.limits
    assert (CFG.max_linear_speed, CFG.max_angular_speed, CFG.linear_accel,
            CFG.angular_accel) == (limits.max_linear_speed, limits.max_angular_speed,
                                   limits.linear_accel, limits.angular_accel)
