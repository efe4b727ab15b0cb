"""The ``base_controller/follow_path`` action (``oval_interfaces/action/FollowPath``).

The continuous mode's motion: a path in the odom frame, then a turn in place, followed by
:class:`oval_ros.base.path_follower.PurePursuit` at the base controller's control rate
with its odometry and its depth safety corridor. The node owns the inputs and the
``cmd_vel`` publisher; this module owns the goals:

- a goal is REJECTED at acceptance (logged and counted) for a path in another frame than
  the odom frame, more than ``MAX_PATH_POSES`` poses, non-finite or absurd coordinates, a
  non-finite or huge spin, no odometry yet, or while a discrete action runs (busy);
- a new goal while one runs preempts it: the old one ends PREEMPTED (stamp 0) and the
  follower takes the new path over from the current command, without a stop;
- a cancel ends the goal CANCELED with a zero Twist at once;
- ARRIVED / BLOCKED wait for the base to come to rest and for the first depth frame
  taken after that, whose stamp the result carries (as ``execute`` does);
- stale odometry, a timeout, a base that will not stop, an exception: zero Twist, and
  the goal ends TIMEOUT or FAILED with the reason.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from enum import Enum
from typing import Any

from builtin_interfaces.msg import Time
from oval_interfaces.action import FollowPath
from rclpy.action.server import ServerGoalHandle
from rclpy.callback_groups import CallbackGroup
from rclpy.node import Node
from rclpy.task import Future

from oval_ros.base.controller import ControllerConfig, Pose2D, is_at_rest
from oval_ros.base.path_follower import FollowState, PurePursuit, PursuitConfig
from oval_ros.geometry import FloatArray
from oval_ros.node_kit.common import DropCounter
from oval_ros.node_kit.goal_action import End, GoalAction
from oval_ros.robot import RobotDescription
from oval_ros.ros_convert import ConversionError, path_to_points

PREFIX = "follow_"
NEXT_GOAL = "applies from the next goal"
# Largest |spin| of a goal (rad): four turns; more is a unit mistake, not a look-around.
MAX_SPIN = 8.0 * math.pi
_F = PursuitConfig()
# (name, default, description, low, high) of PursuitConfig's runtime fields, declared as
# follow_<name>; the motion limits are the robot's, safety_distance the controller's.
FOLLOWER: tuple[tuple[str, float, str, float, float], ...] = (
    ("lookahead_time", _F.lookahead_time, "lookahead = speed times this (s)", 0.05, 10.0),
    ("min_lookahead", _F.min_lookahead, "shortest lookahead (m)", 0.05, 5.0),
    ("max_lookahead", _F.max_lookahead, "longest lookahead (m)", 0.05, 10.0),
    ("regulated_min_radius", _F.regulated_min_radius, "arcs tighter than this slow the "
     "base in proportion (m)", 0.01, 10.0),
    ("approach_distance", _F.approach_distance, "the speed scales down this close to the "
     "end (m)", 0.01, 5.0),
    ("min_approach_speed", _F.min_approach_speed, "slowest speed of the approach (m/s)",
     0.001, 1.0),
    ("goal_tolerance", _F.goal_tolerance, "the path ends this close to its last point (m)",
     0.01, 2.0),
    ("yaw_tolerance", _F.yaw_tolerance, "the spin ends this close to its angle (rad)",
     0.001, 1.0),
    ("rotate_threshold_deg", round(math.degrees(_F.rotate_threshold), 9), "a heading error "
     "to the carrot above this turns in place (deg)", 1.0, 179.0),
    ("rotate_gain", _F.rotate_gain, "yaw rate per radian of error turning in place (1/s)",
     0.1, 20.0),
    ("min_angular_speed", _F.min_angular_speed, "slowest yaw rate turning in place "
     "(rad/s)", 0.001, 2.0),
    ("blocked_time", _F.blocked_time, "standing this long before an obstacle with path "
     "ahead = blocked (s)", 0.05, 60.0),
    ("stall_time", _F.stall_time, "no motion this long although driving = blocked (s)",
     0.1, 60.0),
    ("stall_distance", _F.stall_distance, "motion that resets the stall timer (m)",
     0.001, 1.0),
    ("stall_angle", _F.stall_angle, "turn that resets the stall timer (rad)", 0.001, 1.0),
    ("goal_timeout", _F.goal_timeout, "a goal running longer ends TIMEOUT (s; 0 = none)",
     0.0, 3600.0),
)
NAMES = tuple(PREFIX + name for name, *_ in FOLLOWER)


def follower_config(robot: RobotDescription, v: Mapping[str, Any]) -> PursuitConfig:
    """The follower's configuration from the node's values (ValueError if they clash)."""
    own = {name: float(v[PREFIX + name]) for name, *_ in FOLLOWER
           if name != "rotate_threshold_deg"}
    limits = robot.limits
    return PursuitConfig(
        max_linear_speed=limits.max_linear_speed, max_angular_speed=limits.max_angular_speed,
        linear_accel=limits.linear_accel, angular_accel=limits.angular_accel,
        safety_distance=float(v["safety_distance"]),
        rotate_threshold=math.radians(v[PREFIX + "rotate_threshold_deg"]), **own)


@dataclass(frozen=True)
class BaseIO:
    """What the node lends the action: clock, odometry, clearance, cmd_vel and state.

    ``odom`` gives the recent ``(stamp, pose)`` samples, oldest first; ``rest`` the
    controller's configuration (odom timeout, rest speeds) and the settle and frame
    timeouts; ``busy`` whether a discrete action runs."""

    now: Callable[[], float]
    odom: Callable[[], list[tuple[float, Pose2D]]]
    clearance: Callable[[float, Pose2D], float]
    publish: Callable[[float, float], None]
    rest: Callable[[], tuple[ControllerConfig, float, float]]
    busy: Callable[[], bool]


@dataclass(frozen=True)
class FollowGoal:
    """An accepted request: the path's points (odom frame) and the spin after it."""

    points: FloatArray
    spin: float
    spin_speed: float = 0.0


class FollowPhase(Enum):
    """Where a goal stands after its acceptance."""

    DRIVING = "driving"
    SETTLING = "settling"
    WAITING_FRAME = "waiting_frame"


@dataclass
class Job:
    """The goal in progress."""

    handle: ServerGoalHandle
    future: Future
    phase: FollowPhase
    since: float
    outcome: int = FollowPath.Result.ARRIVED
    message: str = ""
    rest_stamp: float = math.nan
    frame_stamp: Time | None = None
    last_feedback: float = -math.inf


OUTCOMES = {FollowState.ARRIVED: FollowPath.Result.ARRIVED,
            FollowState.BLOCKED: FollowPath.Result.BLOCKED,
            FollowState.TIMEOUT: FollowPath.Result.TIMEOUT,
            FollowState.CANCELED: FollowPath.Result.CANCELED}


class FollowPathAction:
    """Serves ``follow_path`` on ``node``; the node calls :meth:`tick` every control
    period while no discrete action runs, and :meth:`on_depth` for each depth frame."""

    def __init__(self, node: Node, io: BaseIO, drops: DropCounter, odom_frame: str,
                 config: PursuitConfig, feedback_period: float,
                 callback_group: CallbackGroup | None = None) -> None:
        self._node, self._io, self._drops = node, io, drops
        self._odom_frame = odom_frame
        self.config = config  # taken when the next goal starts
        self.feedback_period = feedback_period
        self.follower = PurePursuit(config)
        self._job: Job | None = None
        self._action = GoalAction(
            node, FollowPath, "base_controller/follow_path", accept=self._accept,
            attach=self._attach, cancel=self._cancel, end=self._end_of,
            missing=lambda: FollowPath.Result(outcome=FollowPath.Result.FAILED,
                                              message="goal lost"),
            callback_group=callback_group)

    @property
    def active(self) -> bool:
        """A goal runs (the discrete ``execute`` is refused as busy meanwhile)."""
        return self._job is not None

    # -- goals ------------------------------------------------------------------------
    def _accept(self, request: FollowPath.Goal) -> FollowGoal | None:
        reason, why = None, ""
        try:
            points = path_to_points(request.path, self._odom_frame)
        except ConversionError as err:
            reason, why = "bad_path", str(err)
        else:
            if not (math.isfinite(request.spin) and abs(request.spin) <= MAX_SPIN):
                reason, why = "bad_spin", f"spin {request.spin} rad (|spin| <= {MAX_SPIN:.1f})"
            elif not (math.isfinite(request.spin_speed) and request.spin_speed >= 0.0):
                reason, why = "bad_spin", f"spin_speed {request.spin_speed} rad/s (>= 0)"
            elif self._io.busy():
                reason, why = "follow_busy", "busy: a discrete action is running"
            elif not self._io.odom():
                reason, why = "follow_no_odom", "no odometry received on 'odom'"
        if reason is not None:
            self._drops.drop(reason, f"follow_path goal rejected: {why}")
            self._node.get_logger().warn(f"follow_path goal rejected: {why}")
            return None
        return FollowGoal(points, float(request.spin), float(request.spin_speed))

    def _attach(self, goal: FollowGoal, handle: ServerGoalHandle) -> Future:
        now = self._io.now()
        previous = self._job
        if previous is not None:
            self._complete(previous, FollowPath.Result.PREEMPTED, "preempted by a new goal")
        self.follower.config = self.config
        self.follower.start(goal.points, goal.spin, now, goal.spin_speed)
        job = Job(handle, Future(executor=self._node.executor), FollowPhase.DRIVING, now)
        self._job = job
        return job.future

    def _cancel(self, handle: ServerGoalHandle) -> bool:
        job = self._job
        if job is None or job.handle is not handle:
            return False
        self.follower.cancel()
        self._io.publish(0.0, 0.0)
        self._complete(job, FollowPath.Result.CANCELED, "canceled")
        return True

    @staticmethod
    def _end_of(result: FollowPath.Result, cancel_requested: bool) -> End:
        if result.outcome == FollowPath.Result.ARRIVED:
            return End.SUCCEED
        if result.outcome == FollowPath.Result.CANCELED and cancel_requested:
            return End.CANCELED
        return End.ABORT

    # -- control loop -----------------------------------------------------------------
    def tick(self, now: float) -> None:
        """One control period of the running goal (nothing without one)."""
        job = self._job
        if job is None:
            return
        try:
            self._advance(job, now)
        except Exception as err:  # any bug here must still stop the base
            self._node.get_logger().error(f"follow_path loop failed: {err!r}")
            self.follower.cancel()
            self._io.publish(0.0, 0.0)
            self._complete(job, FollowPath.Result.FAILED, f"internal error: {err}")

    def on_depth(self, stamp: float, header_stamp: Time) -> None:
        """A depth frame arrived (its stamp in seconds and as a message)."""
        job = self._job
        if (job is not None and job.phase is FollowPhase.WAITING_FRAME and job.frame_stamp is None
                and stamp >= job.rest_stamp):
            job.frame_stamp = header_stamp

    def _advance(self, job: Job, now: float) -> None:
        config, settle_timeout, frame_timeout = self._io.rest()
        if job.phase is FollowPhase.DRIVING:
            samples = self._io.odom()
            if not samples or now - samples[-1][0] > config.odom_timeout:
                self.follower.cancel()
                self._io.publish(0.0, 0.0)
                self._complete(job, FollowPath.Result.FAILED, "odometry is stale")
                return
            pose = samples[-1][1]
            command = self.follower.update(pose, self._io.clearance(now, pose), now)
            self._io.publish(command.vx, command.wz)
            if now - job.last_feedback >= self.feedback_period:
                job.last_feedback = now
                self._feedback(job)
            if not command.state.terminal:
                return
            outcome = OUTCOMES.get(command.state, FollowPath.Result.FAILED)
            if command.state in (FollowState.ARRIVED, FollowState.BLOCKED):
                job.phase, job.since = FollowPhase.SETTLING, now
                job.outcome, job.message = outcome, command.message
            else:
                self._complete(job, outcome, command.message)
            return
        self._io.publish(0.0, 0.0)  # keeps a driver with a command watchdog stopped
        if job.phase is FollowPhase.SETTLING:
            samples = self._io.odom()[-16:]
            fresh = bool(samples) and now - samples[-1][0] <= config.odom_timeout
            if fresh and is_at_rest(samples, config):
                job.phase, job.since = FollowPhase.WAITING_FRAME, now
                job.rest_stamp = samples[-1][0]
            elif now - job.since > settle_timeout:
                self._complete(job, FollowPath.Result.FAILED, "the base did not come to "
                               f"rest within {settle_timeout:.1f} s")
            return
        if job.frame_stamp is not None:
            self._complete(job, job.outcome, job.message, job.frame_stamp)
        elif now - job.since > frame_timeout:
            self._complete(job, FollowPath.Result.FAILED, f"{job.message}, but no depth "
                           f"frame came within {frame_timeout:.1f} s of rest")

    def _feedback(self, job: Job) -> None:
        f = self.follower
        job.handle.publish_feedback(FollowPath.Feedback(
            distance_remaining=f.distance_remaining, distance_travelled=f.distance_travelled,
            spun=f.spun, speed=f.speed, clearance=f.clearance))

    def _complete(self, job: Job, outcome: int, message: str,
                  stamp: Time | None = None) -> None:
        if self._job is job:
            self._job = None
        if outcome not in (FollowPath.Result.ARRIVED, FollowPath.Result.PREEMPTED):
            self._node.get_logger().warn(f"follow_path ended: {message}")
        job.future.set_result(FollowPath.Result(
            outcome=outcome, message=message,
            distance_travelled=self.follower.distance_travelled,
            stamp=stamp if stamp is not None else Time()))

    def shutdown(self) -> None:
        """End a running goal (FAILED) and stop serving; the node then sends zero."""
        job = self._job
        if job is not None:
            self.follower.cancel()
            self._complete(job, FollowPath.Result.FAILED, "base_controller is shutting down")
        self._action.server.destroy()
