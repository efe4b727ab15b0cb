"""Continuous path following on a unicycle base: regulated pure pursuit (no ROS).

The continuous mode hands the base a path (points in the odometry frame) and an optional
turn in place after its end; :class:`PurePursuit` turns them into velocity commands,
closing the loop on odometry at the control rate.

Pure pursuit steers along the arc through a *carrot*, the point one lookahead distance
further along the path than the robot's projection on it; the lookahead grows with speed
(``lookahead_time``), clamped to ``[min_lookahead, max_lookahead]``. Past the path's end
the carrot runs on along the last segment, so the steering stays bounded near the goal.
The speed is *regulated* (the idea of Nav2's regulated pure pursuit, written anew here):

- on an arc tighter than ``regulated_min_radius`` the speed scales with the radius;
- within ``approach_distance`` of the end it scales with the distance left (never below
  ``min_approach_speed``) and never exceeds ``sqrt(2 a d)``, so the base stops at the end;
- the depth clearance ahead caps it, ``v <= sqrt(2 a (clearance - safety_distance))``:
  the base slows down and stops at the safety distance; standing there for
  ``blocked_time`` with path still ahead is BLOCKED;
- a heading error to the carrot above ``rotate_threshold`` turns in place first.

Every command obeys the speed and acceleration limits, starting from the previous command:
a new path given while one runs (preemption) is taken over without a stop. The spin after
the end is tracked by summing wrapped yaw differences between updates, so a full
look-around (2 pi) is one continuous turn. A base that moves less than ``stall_distance``
and turns less than ``stall_angle`` for ``stall_time`` is BLOCKED (a bumper, a doorstep).
ARRIVED is reported once the ramp down to zero is done; the other terminal states
(BLOCKED, TIMEOUT, CANCELED) command exactly zero at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from oval_ros.base.controller import Pose2D
from oval_ros.geometry import wrap_angle
from oval_ros.robot import DEFAULT_ROBOT

# A clearance this close to the safety distance asks for rest: the square-root cap would
# otherwise creep towards the obstacle at ever smaller speeds.
CLEARANCE_DEAD_BAND = 0.02
# Blocked ahead with the path this far off the heading (rad): turn to it first.
ALIGN_WHEN_BLOCKED = math.radians(10.0)
# Consecutive path points nearer than this are one point (a zero-length segment has no
# direction).
MIN_SEGMENT = 1e-6
# Update intervals longer than this (a stalled loop) limit the command change as if this
# long had passed: the acceleration limit assumes a steady control loop.
MAX_DT = 0.2


class FollowState(Enum):
    """Where a goal stands; IDLE, FOLLOWING and SPINNING are not terminal. PREEMPTED is
    reported by the node for a goal another one replaced (the follower keeps going)."""

    IDLE = "idle"
    FOLLOWING = "following"
    SPINNING = "spinning"
    ARRIVED = "arrived"
    BLOCKED = "blocked"
    TIMEOUT = "timeout"
    CANCELED = "canceled"
    PREEMPTED = "preempted"

    @property
    def terminal(self) -> bool:
        """The goal is over and the command is zero."""
        return self not in (FollowState.IDLE, FollowState.FOLLOWING, FollowState.SPINNING)


@dataclass(frozen=True)
class FollowCommand:
    """One control output: the velocity command (m/s, rad/s) and the goal's state."""

    vx: float
    wz: float
    state: FollowState
    message: str = ""


@dataclass(frozen=True)
class PursuitConfig:
    """Tunables of :class:`PurePursuit` (SI units: m, rad, s).

    Args:
        lookahead_time: the lookahead is the speed times this (s) ...
        min_lookahead: ... but at least this (m) ...
        max_lookahead: ... and at most this (m).
        regulated_min_radius: arcs tighter than this radius slow the base in proportion (m).
        approach_distance: within this distance of the end the speed scales down (m).
        min_approach_speed: slowest forward speed of the approach (m/s).
        goal_tolerance: the path ends this close to its last point (m).
        yaw_tolerance: the spin ends this close to its angle (rad).
        rotate_threshold: a heading error to the carrot above this turns in place (rad).
        rotate_gain: yaw rate per radian of error when turning in place (1/s).
        min_angular_speed: slowest yaw rate of a turn in place outside its tolerance (rad/s).
        max_linear_speed: forward speed limit (m/s).
        max_angular_speed: yaw-rate limit (rad/s).
        linear_accel: forward acceleration limit, both ways (m/s^2).
        angular_accel: yaw acceleration limit, both ways (rad/s^2).
        safety_distance: the base stops this far short of an obstacle ahead of its front (m).
        blocked_time: standing this long before an obstacle with path ahead is BLOCKED (s).
        stall_time: moving less than the stall distance and angle this long is BLOCKED (s).
        stall_distance: progress in position that resets the stall timer (m).
        stall_angle: progress in heading that resets the stall timer (rad).
        goal_timeout: a goal running longer ends TIMEOUT (s); 0 = no timeout.
    """

    lookahead_time: float = 1.0
    min_lookahead: float = 0.3
    max_lookahead: float = 0.9
    regulated_min_radius: float = 0.9
    approach_distance: float = 0.5
    min_approach_speed: float = 0.05
    goal_tolerance: float = 0.15
    yaw_tolerance: float = 0.05
    rotate_threshold: float = math.radians(60.0)
    rotate_gain: float = 2.0
    min_angular_speed: float = 0.1
    max_linear_speed: float = DEFAULT_ROBOT.limits.max_linear_speed
    max_angular_speed: float = DEFAULT_ROBOT.limits.max_angular_speed
    linear_accel: float = DEFAULT_ROBOT.limits.linear_accel
    angular_accel: float = DEFAULT_ROBOT.limits.angular_accel
    safety_distance: float = 0.30
    blocked_time: float = 1.0
    stall_time: float = 3.0
    stall_distance: float = 0.05
    stall_angle: float = 0.1
    goal_timeout: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, int | float) and math.isfinite(value)):
                raise ValueError(f"{f.name} must be a finite number, got {value!r}")
            if f.name == "goal_timeout" and value < 0.0:
                raise ValueError(f"goal_timeout must be >= 0 (0 = none), got {value}")
            if f.name != "goal_timeout" and value <= 0.0:
                raise ValueError(f"{f.name} must be > 0, got {value}")
        if self.min_lookahead > self.max_lookahead:
            raise ValueError("min_lookahead must not exceed max_lookahead")
        if self.min_approach_speed > self.max_linear_speed:
            raise ValueError("min_approach_speed must not exceed max_linear_speed")
        if self.min_angular_speed > self.max_angular_speed:
            raise ValueError("min_angular_speed must not exceed max_angular_speed")
        if self.rotate_threshold >= math.pi:
            raise ValueError("rotate_threshold must be below pi")


def _step_towards(previous: float, desired: float, max_change: float) -> float:
    return min(max(desired, previous - max_change), previous + max_change)


class PurePursuit:
    """Follows one goal (path, then spin) at a time; :meth:`start`, then :meth:`update`."""

    def __init__(self, config: PursuitConfig | None = None) -> None:
        self.config = config or PursuitConfig()
        self._state = FollowState.IDLE
        self._message = ""
        self._vx = 0.0
        self._wz = 0.0
        self._path = np.zeros((0, 2))
        self._cumulative = np.zeros(0)
        self._segment = 0
        self._s = 0.0
        self._spin = 0.0
        self._spin_speed = 0.0
        self._spun = 0.0
        self._stopping = False
        self._travelled = 0.0
        self._t_start = 0.0
        self._t_last = 0.0
        self._last_pose: Pose2D | None = None
        self._stall_ref: tuple[float, Pose2D] | None = None
        self._blocked_since: float | None = None
        self._stuck_ref: tuple[float, Pose2D] | None = None
        self._clearance = math.inf

    # -- goal -------------------------------------------------------------------------
    def start(self, points: NDArray[np.floating], spin: float, now: float,
              spin_speed: float = 0.0) -> None:
        """Begin a goal: follow ``points`` ((N, 2), odom frame; may be empty), then turn
        ``spin`` rad in place (+ = left; 0 = none). While a goal runs this preempts it
        and the limiter starts from the current command. ValueError for a malformed path
        or non-finite spin / time (the running goal is then untouched). ``spin_speed``
        caps the turn's yaw rate (rad/s; 0 = max_angular_speed): a camera and a detector
        that must see every 30° of a look-around need a slower turn than the base can."""
        path = np.asarray(points, dtype=np.float64)
        if path.size == 0:
            path = np.zeros((0, 2))
        if path.ndim != 2 or path.shape[1] != 2:
            raise ValueError(f"path points must be of shape (N, 2), got {path.shape}")
        if not (np.all(np.isfinite(path)) and math.isfinite(spin) and math.isfinite(now)):
            raise ValueError("path points, spin and time must be finite")
        if not (math.isfinite(spin_speed) and spin_speed >= 0.0):
            raise ValueError(f"spin_speed must be >= 0 rad/s, got {spin_speed}")
        if len(path) > 1:
            keep = np.concatenate([[True], np.linalg.norm(np.diff(path, axis=0), axis=1)
                                   > MIN_SEGMENT])
            path = path[keep]
        if self._state.terminal or self._state is FollowState.IDLE:
            self._vx = self._wz = 0.0
            self._stall_ref = None
            self._blocked_since = None
            self._stuck_ref = None
        # else a preemption: standing before an obstacle and making no progress are the
        # base's, not the goal's, so goals replacing each other faster than blocked_time
        # (an agent replanning at every frame) still end BLOCKED
        self._path = path
        self._cumulative = np.zeros(0)
        self._segment = 0
        self._s = 0.0
        self._spin, self._spun = float(spin), 0.0
        self._spin_speed = float(spin_speed)
        self._stopping = False
        self._travelled = 0.0
        self._t_start = self._t_last = now
        self._last_pose = None
        self._message = ""
        self._state = FollowState.FOLLOWING if len(path) else FollowState.SPINNING

    def cancel(self) -> FollowCommand:
        """End the running goal at once: CANCELED, zero command."""
        if not self._state.terminal and self._state is not FollowState.IDLE:
            return self._finish(FollowState.CANCELED, "canceled")
        return self._output()

    @property
    def state(self) -> FollowState:
        """The current goal's state."""
        return self._state

    @property
    def message(self) -> str:
        """Why the last goal ended (empty while it runs)."""
        return self._message

    @property
    def distance_remaining(self) -> float:
        """Path length from the robot's projection to the end (m); 0 once spinning."""
        if len(self._cumulative) == 0 or self._state is not FollowState.FOLLOWING:
            return 0.0
        return max(float(self._cumulative[-1]) - self._s, 0.0)

    @property
    def distance_travelled(self) -> float:
        """Distance the base drove since the goal began (odometry, m)."""
        return self._travelled

    @property
    def spun(self) -> float:
        """Signed rotation done so far of the spin after the path (rad)."""
        return self._spun

    @property
    def clearance(self) -> float:
        """The clearance of the last update, as used (m; 0 when unknown)."""
        return self._clearance

    @property
    def speed(self) -> float:
        """The last forward command (m/s)."""
        return self._vx

    # -- control ----------------------------------------------------------------------
    def update(self, pose: Pose2D, clearance: float, now: float) -> FollowCommand:
        """One control tick: odometry ``pose``, free gap ``clearance`` ahead of the front
        (m; +inf = nothing seen; NaN or -inf = unknown, treated as 0: no forward motion)
        at time ``now`` (s) -> the command to send. ValueError for a non-finite pose or
        time (the caller must stop the base)."""
        if not (pose.is_finite() and math.isfinite(now)):
            raise ValueError(f"non-finite pose {pose} or time {now}")
        if self._state.terminal or self._state is FollowState.IDLE:
            return self._output()
        cfg = self.config
        gap = clearance if (math.isfinite(clearance) or clearance == math.inf) else 0.0
        self._clearance = max(gap, 0.0)
        dt = min(max(now - self._t_last, 0.0), MAX_DT)
        self._t_last = now
        self._track(pose)
        if cfg.goal_timeout > 0.0 and now - self._t_start > cfg.goal_timeout:
            return self._finish(FollowState.TIMEOUT,
                                f"goal not done after {cfg.goal_timeout:.1f} s")
        if self._state is FollowState.FOLLOWING:
            desired = self._follow(pose, now)
        else:
            desired = self._spin_command()
        if isinstance(desired, FollowCommand):
            return desired
        if self._stalled(pose, now, desired):
            return self._finish(FollowState.BLOCKED,
                                f"no progress for {cfg.stall_time:.1f} s")
        if self._stuck(pose, now):
            return self._finish(FollowState.BLOCKED, "following the path without getting "
                                f"{cfg.stall_distance:.2f} m anywhere")
        self._vx = _step_towards(self._vx, desired[0], cfg.linear_accel * dt)
        self._wz = _step_towards(self._wz, desired[1], cfg.angular_accel * dt)
        if self._stopping and self._vx == 0.0 and self._wz == 0.0:
            what = (f"turned {math.degrees(self._spun):.0f} deg" if self._spin
                    else f"reached the path's end after {self._travelled:.2f} m")
            return self._finish(FollowState.ARRIVED, what)
        return self._output()

    def _track(self, pose: Pose2D) -> None:
        """Distance travelled and spin done since the previous update."""
        last = self._last_pose
        if last is not None:
            self._travelled += math.hypot(pose.x - last.x, pose.y - last.y)
            if self._state is FollowState.SPINNING:
                self._spun += wrap_angle(pose.yaw - last.yaw)
        else:
            self._begin_path(pose)
        self._last_pose = pose

    def _begin_path(self, pose: Pose2D) -> None:
        """A one-point path is a segment from where the robot stands."""
        if len(self._path) == 1:
            here = np.array([[pose.x, pose.y]])
            if np.linalg.norm(self._path[0] - here[0]) > MIN_SEGMENT:
                self._path = np.concatenate([here, self._path])
        lengths = np.linalg.norm(np.diff(self._path, axis=0), axis=1)
        self._cumulative = np.concatenate([[0.0], np.cumsum(lengths)])

    def _follow(self, pose: Pose2D, now: float) -> tuple[float, float] | FollowCommand:
        cfg = self.config
        self._project(pose)
        end = self._path[-1]
        to_end = math.hypot(end[0] - pose.x, end[1] - pose.y)
        remaining = self.distance_remaining
        if to_end <= cfg.goal_tolerance and (remaining <= 0.5 * cfg.goal_tolerance
                                             or len(self._path) == 1):
            if self._spin != 0.0:
                self._state = FollowState.SPINNING
                return self._spin_command()
            self._stopping = True
            return 0.0, 0.0
        lookahead = min(max(abs(self._vx) * cfg.lookahead_time, cfg.min_lookahead),
                        cfg.max_lookahead)
        cx, cy = self._carrot(self._s + lookahead)
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        dx, dy = cx - pose.x, cy - pose.y
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        heading_error = math.atan2(ly, lx)
        if abs(heading_error) > cfg.rotate_threshold:
            self._blocked_since = None
            return 0.0, self._turn_rate(heading_error)
        curvature = 2.0 * ly / max(lx * lx + ly * ly, 1e-9)
        v = cfg.max_linear_speed
        if abs(curvature) * cfg.regulated_min_radius > 1.0:
            v /= abs(curvature) * cfg.regulated_min_radius
        if to_end < cfg.approach_distance:
            v = min(v, max(v * to_end / cfg.approach_distance, cfg.min_approach_speed))
        v = min(v, math.sqrt(2.0 * cfg.linear_accel * to_end))
        free = self._clearance - cfg.safety_distance
        if free <= CLEARANCE_DEAD_BAND:
            if abs(heading_error) > ALIGN_WHEN_BLOCKED:
                # The corridor looks straight ahead while the path bends away: a round base
                # turns in place safely, so face the path before judging it blocked.
                self._blocked_since = None
                return 0.0, self._turn_rate(heading_error)
            if self._blocked_since is None:
                self._blocked_since = now
            if now - self._blocked_since >= cfg.blocked_time and self._vx == 0.0:
                return self._finish(FollowState.BLOCKED,
                                    f"obstacle {self._clearance:.2f} m ahead with "
                                    f"{remaining:.2f} m of path left")
            return 0.0, 0.0
        self._blocked_since = None
        v = min(v, math.sqrt(2.0 * cfg.linear_accel * free))
        w = v * curvature
        if abs(w) > cfg.max_angular_speed:  # keep the arc, slow down along it
            v *= cfg.max_angular_speed / abs(w)
            w = math.copysign(cfg.max_angular_speed, w)
        return v, w

    def _spin_command(self) -> tuple[float, float]:
        left = self._spin - self._spun
        if abs(left) <= self.config.yaw_tolerance:
            self._stopping = True
            return 0.0, 0.0
        rate = self._turn_rate(left)
        if self._spin_speed > 0.0:
            rate = math.copysign(min(abs(rate), max(self._spin_speed,
                                                    self.config.min_angular_speed)), rate)
        return 0.0, rate

    def _turn_rate(self, error: float) -> float:
        """Yaw rate towards ``error`` (rad): decelerating so as to stop on it."""
        cfg = self.config
        rate = min(cfg.max_angular_speed, cfg.rotate_gain * abs(error),
                   math.sqrt(2.0 * cfg.angular_accel * abs(error)))
        return math.copysign(max(rate, cfg.min_angular_speed), error)

    def _project(self, pose: Pose2D) -> None:
        """Advance the projection along the path: the nearest point on the segments from
        the current one to a few lookaheads ahead (a path crossing itself further on
        cannot capture it)."""
        p = np.array([pose.x, pose.y])
        horizon = self._s + 2.0 * self.config.max_lookahead + 2.0 * self.config.goal_tolerance
        best, best_s, best_i = math.inf, self._s, self._segment
        for i in range(self._segment, len(self._path) - 1):
            if self._cumulative[i] > horizon:
                break
            a, b = self._path[i], self._path[i + 1]
            ab = b - a
            length = float(self._cumulative[i + 1] - self._cumulative[i])
            t = min(max(float(np.dot(p - a, ab)) / (length * length), 0.0), 1.0)
            d = float(np.linalg.norm(a + t * ab - p))
            if d < best:
                best, best_s, best_i = d, float(self._cumulative[i]) + t * length, i
        if best_s >= self._s:  # never backwards along the path
            self._s, self._segment = best_s, best_i

    def _carrot(self, s: float) -> tuple[float, float]:
        """The point at arc length ``s``; beyond the end, on along the last segment."""
        total = float(self._cumulative[-1])
        if s >= total:
            a, b = self._path[-2], self._path[-1]
            direction = (b - a) / float(np.linalg.norm(b - a))
            point = b + (s - total) * direction
            return float(point[0]), float(point[1])
        i = int(np.searchsorted(self._cumulative, s, side="right")) - 1
        i = min(max(i, 0), len(self._path) - 2)
        a, b = self._path[i], self._path[i + 1]
        t = (s - float(self._cumulative[i])) / float(self._cumulative[i + 1]
                                                     - self._cumulative[i])
        point = a + t * (b - a)
        return float(point[0]), float(point[1])

    def _stalled(self, pose: Pose2D, now: float, desired: tuple[float, float]) -> bool:
        """No motion for stall_time although motion is asked for (standing before an
        obstacle is the clearance's to judge, and the ramp down at the end is no stall)."""
        cfg = self.config
        ref = self._stall_ref
        if (ref is None or desired == (0.0, 0.0)
                or math.hypot(pose.x - ref[1].x, pose.y - ref[1].y) > cfg.stall_distance
                or abs(wrap_angle(pose.yaw - ref[1].yaw)) > cfg.stall_angle):
            self._stall_ref = (now, pose)
            return False
        return now - ref[0] > cfg.stall_time

    def _stuck(self, pose: Pose2D, now: float) -> bool:
        """Following for ``stall_time`` plus a half turn without moving ``stall_distance``:
        turning does not count here, so a base pressed against something beside the
        corridor (a door jamb on an arc), which turns and pushes by turns, ends BLOCKED."""
        cfg = self.config
        ref = self._stuck_ref
        if (self._state is not FollowState.FOLLOWING or ref is None
                or math.hypot(pose.x - ref[1].x, pose.y - ref[1].y) > cfg.stall_distance):
            self._stuck_ref = (now, pose)
            return False
        return now - ref[0] > cfg.stall_time + math.pi / cfg.max_angular_speed

    def _finish(self, state: FollowState, message: str) -> FollowCommand:
        self._state, self._message = state, message
        self._vx = self._wz = 0.0
        self._stopping = False
        return self._output()

    def _output(self) -> FollowCommand:
        return FollowCommand(self._vx, self._wz, self._state, self._message)
