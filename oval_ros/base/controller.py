"""Closed-loop execution of one discrete action on a velocity-driven base (no ROS).

A real base takes velocity commands (forward speed ``vx`` in m/s, yaw rate ``wz`` in rad/s)
and reports odometry. :class:`BaseController` turns one of the paper's discrete actions into
a stream of such commands, closing the loop on odometry:

- MOVE_FORWARD drives the distance travelled along the *start* heading to the step length,
  with a small proportional heading hold towards the start yaw (lateral drift is not
  corrected: the step is short and the planner replans from the reported pose);
- TURN_LEFT / TURN_RIGHT drive the wrapped yaw error to ``start_yaw +/- turn_step``.

Speeds follow a trapezoidal profile: accelerate at the limit, cruise at the speed limit and
decelerate so as to arrive, ``|v| <= sqrt(2 * a * remaining)``; a proportional zone near the
target (``|v| <= approach_gain * remaining``) avoids the infinite slope of the square root,
which with a latent base makes the robot hunt around the target. Every command obeys both
the speed and the acceleration limits; every terminal state commands exactly zero.

Safety: forward motion is refused (BLOCKED) when the obstacle clearance ahead is below the
safety distance, and the clearance caps the forward profile like a second target, so the
robot decelerates to a stop at the safety distance instead of braking hard. A robot that
makes no progress for ``stall_time`` is BLOCKED as well (a bumper, a doorstep, a person).

LOOK_UP / LOOK_DOWN are REFUSED: this controller drives a base whose camera cannot tilt (the
OVAL agent never sends them); a pan-tilt head would need its own joint controller.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, fields
from enum import Enum

from oval_ros.actions import FORWARD_STEP_M, TURN_ANGLE_RAD, Action
from oval_ros.geometry import wrap_angle
from oval_ros.robot import DEFAULT_ROBOT

TILT_REFUSAL = "this base's camera cannot tilt"


class ControlState(Enum):
    """Where one action stands; every state but RUNNING is terminal."""

    RUNNING = "running"
    DONE = "done"
    BLOCKED = "blocked"
    TIMEOUT = "timeout"
    STALE_ODOM = "stale_odom"
    REFUSED = "refused"


@dataclass(frozen=True)
class Pose2D:
    """A base pose in the odometry frame: metres and radians (yaw counter-clockwise)."""

    x: float
    y: float
    yaw: float

    def is_finite(self) -> bool:
        """All three components are finite numbers."""
        return math.isfinite(self.x) and math.isfinite(self.y) and math.isfinite(self.yaw)


@dataclass(frozen=True)
class Command:
    """One control output: the velocity command and the state it leaves the action in."""

    vx: float
    wz: float
    state: ControlState
    message: str = ""

    @property
    def terminal(self) -> bool:
        """The action is over (the command is then exactly zero)."""
        return self.state is not ControlState.RUNNING


@dataclass(frozen=True)
class ControllerConfig:
    """Limits, tolerances and timing of the controller (SI units: m, rad, s, Hz).

    Args:
        max_linear_speed: forward speed limit (m/s).
        max_angular_speed: yaw-rate limit (rad/s).
        linear_accel: forward acceleration limit, speeding up and slowing down (m/s^2).
        angular_accel: yaw acceleration limit (rad/s^2).
        position_tolerance: a forward step ends this close to its target (m).
        yaw_tolerance: a turn ends this close to its target (rad).
        control_rate: rate of :meth:`BaseController.update` calls (Hz).
        action_timeout: an action still running after this long is abandoned (s).
        odom_timeout: odometry older than this (relative to now) stops the action (s).
        safety_distance: forward motion stops or is refused when the free gap ahead of the
            robot's front is smaller (m).
        forward_step: length of MOVE_FORWARD (m).
        turn_step: angle of TURN_LEFT / TURN_RIGHT (rad).
        approach_gain: slope of the proportional zone near a target (1/s).
        heading_gain: heading hold of MOVE_FORWARD, yaw rate per radian of error (1/s).
        min_linear_speed: slowest forward command outside the dead band, so that the
            last millimetres are driven, not crept or stuck in static friction (m/s).
        min_angular_speed: slowest yaw-rate command outside the dead band (rad/s).
        rest_linear_speed: "nearly at rest" below this measured speed (m/s); must be
            below ``min_linear_speed``.
        rest_angular_speed: "nearly at rest" below this measured yaw rate (rad/s); must be
            below ``min_angular_speed``.
        stall_time: no progress for this long while driving means BLOCKED (s).
    """

    # The base's motion limits: the simulated robot's unless a description says otherwise.
    max_linear_speed: float = DEFAULT_ROBOT.limits.max_linear_speed
    max_angular_speed: float = DEFAULT_ROBOT.limits.max_angular_speed
    linear_accel: float = DEFAULT_ROBOT.limits.linear_accel
    angular_accel: float = DEFAULT_ROBOT.limits.angular_accel
    position_tolerance: float = 0.02
    yaw_tolerance: float = 0.035
    control_rate: float = 20.0
    action_timeout: float = 10.0
    odom_timeout: float = 0.5
    safety_distance: float = 0.30
    forward_step: float = FORWARD_STEP_M
    turn_step: float = TURN_ANGLE_RAD
    approach_gain: float = 2.0
    heading_gain: float = 1.5
    min_linear_speed: float = 0.03
    min_angular_speed: float = 0.1
    rest_linear_speed: float = 0.01
    rest_angular_speed: float = 0.03
    stall_time: float = 2.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0.0):
                raise ValueError(f"{f.name} must be a positive finite number, got {value!r}")
        if self.turn_step >= math.pi:
            raise ValueError(f"turn_step {self.turn_step} rad must be below pi")
        if not (self.min_linear_speed <= self.max_linear_speed
                and self.min_angular_speed <= self.max_angular_speed):
            raise ValueError("minimum speeds must not exceed the maximum speeds")
        if not (self.rest_linear_speed < self.min_linear_speed
                and self.rest_angular_speed < self.min_angular_speed):
            raise ValueError("rest speeds must be below the minimum speeds")

    @property
    def period(self) -> float:
        """Nominal time between two updates (s)."""
        return 1.0 / self.control_rate


# Inside this fraction of the tolerance the profile asks for rest: the command ramps down
# there and the robot coasts (latency, lag) towards the target instead of past it.
DEAD_BAND = 0.25


def profile_speed(
    remaining: float, v_max: float, accel: float, gain: float, v_min: float, dead_band: float
) -> float:
    """Signed speed towards ``remaining`` (signed): zero inside ``dead_band``, else
    ``min(v_max, sqrt(2 a d), gain d)`` with d the distance left, but at least ``v_min``."""
    distance = abs(remaining)
    if distance <= dead_band:
        return 0.0
    speed = max(v_min, min(v_max, math.sqrt(2.0 * accel * distance), gain * distance))
    return math.copysign(speed, remaining)


def odom_speeds(
    samples: Sequence[tuple[float, Pose2D]], window: float
) -> tuple[float, float]:
    """Planar speed (m/s) and yaw rate (rad/s) over the last ``window`` seconds of
    ``(stamp, pose)`` samples (oldest first); (0, 0) with fewer than two distinct stamps.

    A window of a few samples, not the last pair: a pose quantised or jittered by a few
    millimetres would otherwise read as motion."""
    if len(samples) < 2:
        return 0.0, 0.0
    t1, p1 = samples[-1]
    t0, p0 = samples[0]
    for stamp, pose in reversed(samples):
        if t1 - stamp >= window:
            t0, p0 = stamp, pose
            break
    if t1 - t0 <= 0.0:
        return 0.0, 0.0
    dt = t1 - t0
    return math.hypot(p1.x - p0.x, p1.y - p0.y) / dt, abs(wrap_angle(p1.yaw - p0.yaw)) / dt


def is_at_rest(samples: Sequence[tuple[float, Pose2D]], config: ControllerConfig) -> bool:
    """Odometry says the base is nearly still (over two control periods)."""
    speed, yaw_rate = odom_speeds(samples, 2.0 * config.period)
    return speed <= config.rest_linear_speed and yaw_rate <= config.rest_angular_speed


def _step_towards(previous: float, desired: float, max_change: float) -> float:
    return min(max(desired, previous - max_change), previous + max_change)


class BaseController:
    """Executes one discrete action at a time; call :meth:`begin`, then :meth:`update`."""

    def __init__(self, config: ControllerConfig | None = None) -> None:
        self.config = config or ControllerConfig()
        self._action: Action | None = None
        self._start = Pose2D(0.0, 0.0, 0.0)
        self._t_begin = 0.0
        self._t_last = 0.0
        self._vx = 0.0
        self._wz = 0.0
        self._result: Command | None = None
        # Recent odometry samples with distinct stamps, for the measured speeds.
        self._history: deque[tuple[float, Pose2D]] = deque(maxlen=32)
        self._stall_ref = (0.0, 0.0)

    @property
    def active(self) -> bool:
        """An action has begun and has not ended."""
        return self._action is not None and self._result is None

    @property
    def result(self) -> Command | None:
        """The terminal command of the last action, once it has ended."""
        return self._result

    def begin(
        self,
        action: int,
        start: Pose2D,
        now: float,
        odom_stamp: float | None = None,
        clearance: float = math.inf,
    ) -> Command:
        """Start ``action`` from the odometry pose ``start`` at time ``now`` (s).

        ``odom_stamp`` is the stamp of that pose (default: ``now``); ``clearance`` the free
        gap ahead of the robot's front (m, inf = nothing seen). Returns the first command:
        terminal at once for STOP (DONE), a tilt or unknown action (REFUSED), invalid or
        stale odometry, and a forward step with an obstacle inside the safety distance
        (BLOCKED).
        """
        self._action = None
        self._result = None
        self._vx = self._wz = 0.0
        self._history.clear()
        self._t_begin = self._t_last = now
        stamp = now if odom_stamp is None else odom_stamp
        try:
            act = Action(action)
        except ValueError:
            return self._finish(ControlState.REFUSED, f"unknown action {action}")
        self._action = act
        if act in (Action.LOOK_UP, Action.LOOK_DOWN):
            return self._finish(ControlState.REFUSED, TILT_REFUSAL)
        if not (math.isfinite(now) and math.isfinite(stamp) and start.is_finite()):
            return self._finish(ControlState.REFUSED, "non-finite start pose or time")
        if now - stamp > self.config.odom_timeout:
            return self._finish(ControlState.STALE_ODOM,
                                f"odometry is {now - stamp:.2f} s old at the start")
        if act == Action.STOP:
            return self._finish(ControlState.DONE, "stopped")
        if act == Action.MOVE_FORWARD:
            blocked = self._clearance_refusal(clearance)
            if blocked is not None:
                return blocked
        self._start = start
        self._stall_ref = (now, 0.0)
        self._history.append((stamp, start))
        return Command(0.0, 0.0, ControlState.RUNNING)

    def update(
        self, now: float, pose: Pose2D, odom_stamp: float, clearance: float = math.inf
    ) -> Command:
        """One control tick: the latest odometry ``pose`` (stamped ``odom_stamp``) and the
        clearance ahead (m; only MOVE_FORWARD reads it) -> the command to send now."""
        if self._result is not None:
            return self._result
        if self._action is None:
            return Command(0.0, 0.0, ControlState.REFUSED, "no action has begun")
        cfg = self.config
        if not (math.isfinite(now) and math.isfinite(odom_stamp) and pose.is_finite()):
            return self._finish(ControlState.REFUSED, "non-finite odometry or time")
        if now - odom_stamp > cfg.odom_timeout:
            return self._finish(ControlState.STALE_ODOM,
                                f"odometry is {now - odom_stamp:.2f} s old")
        if now - self._t_begin > cfg.action_timeout:
            return self._finish(ControlState.TIMEOUT,
                                f"action not finished after {cfg.action_timeout:.1f} s")
        dt = min(max(now - self._t_last, 0.0), cfg.period)
        self._t_last = now
        progress = self._progress(pose)
        if not self._history or odom_stamp > self._history[-1][0]:
            self._history.append((odom_stamp, pose))
        at_rest = is_at_rest(self._history, cfg)
        if self._action == Action.MOVE_FORWARD:
            return self._forward(now, dt, pose, progress, clearance, at_rest)
        return self._turn(now, dt, progress, at_rest)

    # -- actions ----------------------------------------------------------------------
    def _forward(
        self, now: float, dt: float, pose: Pose2D, progress: float, clearance: float,
        at_rest: bool,
    ) -> Command:
        cfg = self.config
        if math.isnan(clearance):
            return self._finish(ControlState.REFUSED, "obstacle clearance ahead is unknown")
        remaining = cfg.forward_step - progress
        small = cfg.linear_accel * cfg.period
        if abs(remaining) <= cfg.position_tolerance and at_rest and abs(self._vx) <= small:
            return self._finish(ControlState.DONE, f"moved {progress:.3f} m")
        if remaining > cfg.position_tolerance:
            blocked = self._clearance_refusal(clearance)
            if blocked is not None:
                return blocked
        # The obstacle is a second target: stop at the safety distance, not past it.
        to_obstacle = clearance - cfg.safety_distance
        limited = to_obstacle < remaining
        target = min(remaining, to_obstacle)
        if limited and target <= cfg.position_tolerance and at_rest and abs(self._vx) <= small:
            return self._finish(ControlState.BLOCKED,
                                f"stopped {clearance:.2f} m short of an obstacle after "
                                f"{progress:.3f} m")
        stalled = self._stalled(now, progress, cfg.position_tolerance / 2.0)
        if stalled is not None:
            return stalled
        desired = profile_speed(target, cfg.max_linear_speed, cfg.linear_accel,
                                cfg.approach_gain, cfg.min_linear_speed,
                                DEAD_BAND * cfg.position_tolerance)
        heading_error = wrap_angle(self._start.yaw - pose.yaw)
        desired_wz = min(max(cfg.heading_gain * heading_error, -cfg.max_angular_speed),
                         cfg.max_angular_speed)
        return self._command(desired, desired_wz, dt)

    def _turn(self, now: float, dt: float, progress: float, at_rest: bool) -> Command:
        cfg = self.config
        remaining = cfg.turn_step - progress
        small = cfg.angular_accel * cfg.period
        if abs(remaining) <= cfg.yaw_tolerance and at_rest and abs(self._wz) <= small:
            return self._finish(ControlState.DONE, f"turned {math.degrees(progress):.1f} deg")
        stalled = self._stalled(now, progress, cfg.yaw_tolerance / 2.0)
        if stalled is not None:
            return stalled
        desired = profile_speed(remaining, cfg.max_angular_speed, cfg.angular_accel,
                                cfg.approach_gain, cfg.min_angular_speed,
                                DEAD_BAND * cfg.yaw_tolerance)
        sign = 1.0 if self._action == Action.TURN_LEFT else -1.0
        return self._command(0.0, sign * desired, dt)

    # -- helpers ----------------------------------------------------------------------
    def _progress(self, pose: Pose2D) -> float:
        """Forward: distance along the start heading; turns: yaw turned towards the target
        (positive in the turn's direction, wrapped, so a 30 deg turn never aliases)."""
        if self._action == Action.MOVE_FORWARD:
            c, s = math.cos(self._start.yaw), math.sin(self._start.yaw)
            return (pose.x - self._start.x) * c + (pose.y - self._start.y) * s
        sign = 1.0 if self._action == Action.TURN_LEFT else -1.0
        return sign * wrap_angle(pose.yaw - self._start.yaw)

    def _stalled(self, now: float, progress: float, min_progress: float) -> Command | None:
        t_ref, p_ref = self._stall_ref
        if abs(progress - p_ref) >= min_progress:
            self._stall_ref = (now, progress)
            return None
        if now - t_ref > self.config.stall_time:
            return self._finish(ControlState.BLOCKED,
                                f"stalled: no progress for {now - t_ref:.1f} s")
        return None

    def _clearance_refusal(self, clearance: float) -> Command | None:
        if math.isnan(clearance):
            return self._finish(ControlState.REFUSED, "obstacle clearance ahead is unknown")
        if clearance < self.config.safety_distance:
            return self._finish(ControlState.BLOCKED,
                                f"obstacle {clearance:.2f} m ahead, inside the safety "
                                f"distance {self.config.safety_distance:.2f} m")
        return None

    def _command(self, desired_vx: float, desired_wz: float, dt: float) -> Command:
        cfg = self.config
        self._vx = _step_towards(self._vx, desired_vx, cfg.linear_accel * dt)
        self._wz = _step_towards(self._wz, desired_wz, cfg.angular_accel * dt)
        return Command(self._vx, self._wz, ControlState.RUNNING)

    def _finish(self, state: ControlState, message: str) -> Command:
        self._vx = self._wz = 0.0
        self._result = Command(0.0, 0.0, state, message)
        return self._result
