"""``base_controller`` node: the discrete-action step service on a velocity-driven base.

Serves ``base_controller/execute`` with ``oval_interfaces/srv/ExecuteAction``, the type the
simulator's ``sim/step`` serves too, so the navigation node can drive a real base
(``cmd_vel`` in, ``odom`` out, plus a depth camera) exactly as it drives ``sim/step``.
Each request runs one action closed-loop on odometry
(:class:`oval_ros.base.controller.BaseController`), with a depth safety corridor ahead
(:func:`oval_ros.base.clearance.forward_clearance`).

The answer:
- ``success``: the action ran (DONE, or BLOCKED by an obstacle or a stall) and a depth frame
  taken after the base came to rest arrived; false for refusals (busy, tilt, unknown
  action), stale or missing odometry, timeouts, and a base that will not stop;
- ``collided``: blocked by the safety corridor or stalled;
- ``step_count``: actions executed (successful answers) since start-up;
- ``pose``: the latest odometry pose, in the **odom frame** (not ``map``: this node has no
  localisation; the caller owns the odom -> map relation);
- ``camera_tilt``: 0 (the camera cannot tilt);
- ``stamp``: the stamp of the first depth frame taken after the base came to rest, so the
  caller's percept shows the pose it is given.

A zero Twist goes out on every exit path: done, blocked, refused, failed, an exception in
the control loop, and node shutdown (:meth:`BaseControllerNode.destroy_node`, waiting for
the reliable publisher's acknowledgement).

Concurrency: the service callback is a coroutine awaiting an rclpy Future that the control
timer completes, so no executor thread sleeps. The service sits in a reentrant callback
group, so a second request is taken while the first is pending and refused as busy; timer
and subscriptions share one mutually exclusive group. One thread (the default executor)
runs them all, which keeps the shared state free of locks.

Also serves ``base_controller/follow_path`` (``oval_interfaces/action/FollowPath``, the
continuous mode: :mod:`oval_ros.nodes.base_follow_action`) on the same odometry, corridor
and timer; an ``execute`` request while a path runs is refused as busy, and vice versa.

Parameters (:mod:`oval_ros.node_kit.runtime_params`): the controller's gains, tolerances,
steps and timeouts apply from the next action, the follower's (``follow_*``) from the next
goal, the safety corridor from the next depth
frame, the settle/frame/depth timeouts at once; the control rate is read-only.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from enum import Enum
from functools import partial
from typing import Any

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose, Twist
from nav_msgs.msg import Odometry
from oval_interfaces.srv import ExecuteAction
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.task import Future
from sensor_msgs.msg import CameraInfo, Image

from oval_ros import qos
from oval_ros.base.clearance import CorridorConfig, forward_clearance, propagate_clearance
from oval_ros.base.controller import (
    BaseController,
    Command,
    ControllerConfig,
    ControlState,
    Pose2D,
    is_at_rest,
)
from oval_ros.geometry import CameraIntrinsics, yaw_of
from oval_ros.node_kit.common import DropCounter, guard_callback, run_node
from oval_ros.node_kit.robot_params import declare_robot
from oval_ros.node_kit.runtime_params import AT_ONCE, SHARED_FRAMES, RuntimeParameters, fixed
from oval_ros.node_kit.stamp_params import declare_stamp_guard
from oval_ros.nodes import base_follow_action as follow
from oval_ros.robot import RobotDescription
from oval_ros.ros_convert import (
    ConversionError,
    camera_info_to_intrinsics,
    depth_to_metres,
    pose_to_matrix,
    stamp_to_seconds,
)
from oval_ros.stamp_guard import ahead_of_clock

# Odometry kept for the pose at a depth frame's stamp and for the measured speeds.
ODOM_HISTORY = 200
NEXT_ACTION = "applies from the next action"
NEXT_DEPTH = "applies from the next depth frame"
_D, _C = ControllerConfig(), CorridorConfig()
# (name, default, description, low, high) of ControllerConfig's runtime fields; the motion
# limits are the robot's, the control rate is read-only (the timer's period).
CONTROLLER: tuple[tuple[str, float, str, float, float], ...] = (
    ("position_tolerance", _D.position_tolerance, "forward step done this close (m)",
     0.001, 0.5),
    ("yaw_tolerance", _D.yaw_tolerance, "turn done this close (rad)", 0.001, 0.5),
    ("action_timeout", _D.action_timeout, "an action running longer fails (s)", 0.1, 120.0),
    ("odom_timeout", _D.odom_timeout, "odometry older than this stops the action (s)",
     0.01, 10.0),
    ("safety_distance", _D.safety_distance, "forward motion stops when the gap ahead of the "
     "robot's front is smaller (m)", 0.01, 5.0),
    ("forward_step", _D.forward_step, "length of MOVE_FORWARD (m)", 0.01, 5.0),
    ("turn_step_deg", math.degrees(_D.turn_step), "angle of TURN_LEFT / TURN_RIGHT (deg)",
     1.0, 179.0),
    ("approach_gain", _D.approach_gain, "proportional slope near a target (1/s)", 0.1, 20.0),
    ("heading_gain", _D.heading_gain, "heading hold during MOVE_FORWARD (1/s)", 0.01, 20.0),
    ("min_linear_speed", _D.min_linear_speed, "slowest forward command outside the dead "
     "band (m/s)", 0.001, 1.0),
    ("min_angular_speed", _D.min_angular_speed, "slowest yaw-rate command outside the dead "
     "band (rad/s)", 0.001, 2.0),
    ("rest_linear_speed", _D.rest_linear_speed, "at rest below this measured speed (m/s; "
     "below min_linear_speed)", 0.0001, 1.0),
    ("rest_angular_speed", _D.rest_angular_speed, "at rest below this measured yaw rate "
     "(rad/s; below min_angular_speed)", 0.0001, 2.0),
    ("stall_time", _D.stall_time, "no progress this long while driving = blocked (s)",
     0.1, 60.0),
)
CORRIDOR = ("lateral_margin", "floor_margin", "near_range", "depth_stride")
TIMEOUTS = ("depth_timeout", "settle_timeout", "frame_timeout")


def controller_config(robot: RobotDescription, control_rate: float,
                      v: Mapping[str, Any]) -> ControllerConfig:
    """The controller's configuration (ValueError when the speeds contradict)."""
    own = {name: float(v[name]) for name, *_ in CONTROLLER if name != "turn_step_deg"}
    return ControllerConfig(
        max_linear_speed=robot.limits.max_linear_speed,
        max_angular_speed=robot.limits.max_angular_speed,
        linear_accel=robot.limits.linear_accel, angular_accel=robot.limits.angular_accel,
        control_rate=control_rate, turn_step=math.radians(v["turn_step_deg"]), **own)


def corridor_config(robot: RobotDescription, v: Mapping[str, Any]) -> CorridorConfig:
    """The safety corridor (ValueError when floor_margin reaches the robot's height)."""
    return CorridorConfig.from_robot(robot, lateral_margin=v["lateral_margin"],
                                     floor_margin=v["floor_margin"],
                                     near_range=v["near_range"], stride=v["depth_stride"])


class Phase(Enum):
    """Where a running request stands."""

    DRIVING = "driving"
    SETTLING = "settling"
    WAITING_FRAME = "waiting_frame"


@dataclass
class ActionReply:
    """What a finished request answers."""

    success: bool
    message: str
    collided: bool = False
    stamp: Time | None = None


@dataclass
class Run:
    """One request in progress."""

    future: Future
    phase: Phase
    since: float
    result: Command | None = None
    rest_stamp: float = math.nan
    frame_stamp: Time | None = None


@dataclass(frozen=True)
class OdomSample:
    """One valid odometry message."""

    stamp: float
    pose: Pose2D
    msg_pose: Pose


@dataclass(frozen=True)
class Clearance:
    """The corridor gap of one depth frame and the odometry pose it was taken from."""

    gap: float
    stamp: float
    pose: Pose2D | None


class BaseControllerNode(Node):
    """Thin adapter around :class:`BaseController` and :func:`forward_clearance`."""

    def __init__(self) -> None:
        super().__init__("base_controller")
        robot = declare_robot(self)
        p = self._params = RuntimeParameters(self)
        rate = float(fixed(self, "control_rate", _D.control_rate, "cmd_vel rate while an "
                           "action runs (Hz)", "the control timer is made at start",
                           1.0, 200.0))
        for name, default, description, low, high in CONTROLLER:
            p.declare(name, float(default), description, low, high, NEXT_ACTION)
        # Taken by the controller when the next action begins (_execute).
        self.config = p.bind([name for name, *_ in CONTROLLER],
                             partial(controller_config, robot, rate),
                             partial(setattr, self, "config"))
        p.declare("lateral_margin", _C.lateral_margin, "corridor half-width beyond the "
                  "radius (m)", 0.0, 1.0, NEXT_DEPTH)
        p.declare("floor_margin", _C.floor_margin, "lower points are floor, not obstacles "
                  "(m; below robot.height)", 0.0, 1.0, NEXT_DEPTH)
        # Its own: a camera that never reports -inf (0 = no return) needs 0 here.
        p.declare("near_range", robot.sensor.depth_min, "depth sensor minimum range: -inf "
                  "pixels (REP 118) are obstacles before it; 0 ignores them (m; default "
                  "robot.sensor.depth_min)", 0.0, 5.0, NEXT_DEPTH)
        p.declare("depth_stride", _C.stride, "use every n-th depth row and column", 1, 32,
                  NEXT_DEPTH)
        self.corridor = p.bind(CORRIDOR, partial(corridor_config, robot),
                               partial(setattr, self, "corridor"))
        p.declare("depth_timeout", 0.5, "a depth frame older than this leaves the clearance "
                  "unknown: forward refused (s)", 0.01, 10.0, AT_ONCE)
        p.declare("settle_timeout", 2.0, "the base must be at rest this long after the last "
                  "command (s)", 0.1, 30.0, AT_ONCE)
        p.declare("frame_timeout", 2.0, "wait this long for a depth frame taken after the "
                  "base came to rest (s)", 0.1, 30.0, AT_ONCE)
        self._depth_timeout, self._settle_timeout, self._frame_timeout = p.bind(
            TIMEOUTS, lambda v: tuple(float(v[n]) for n in TIMEOUTS), self._set_timeouts)
        # One odom or depth message stamped far ahead would otherwise block every later
        # odometry (out of order) or keep one clearance "fresh" for ever.
        self._stamps = declare_stamp_guard(self)
        odom_frame = fixed(self, "odom_frame", "odom", "frame follow_path goals must be in "
                           "(REP 105; an empty frame_id means this one)", SHARED_FRAMES)
        for name, default, description, low, high in follow.FOLLOWER:
            p.declare(follow.PREFIX + name, float(default), description, low, high,
                      follow.NEXT_GOAL)
        # Applied to the action lazily: it is made below, a change can only come later.
        follower = p.bind([*follow.NAMES, "safety_distance"],
                          partial(follow.follower_config, robot),
                          lambda c: setattr(self._follow, "config", c))
        feedback = p.declare("follow_feedback_period", 0.2, "follow_path feedback at most "
                             "this often (s)", 0.02, 10.0, AT_ONCE)
        p.bind(["follow_feedback_period"], lambda v: float(v["follow_feedback_period"]),
               lambda t: setattr(self._follow, "feedback_period", t))

        self.drops = DropCounter(self)
        self.controller = BaseController(self.config)
        self._odom: deque[OdomSample] = deque(maxlen=ODOM_HISTORY)
        self._intrinsics: CameraIntrinsics | None = None
        self._clearance: Clearance | None = None
        self._run: Run | None = None
        self.step_count = 0

        io_group = MutuallyExclusiveCallbackGroup()
        self._pub_cmd = self.create_publisher(Twist, "cmd_vel", qos.COMMANDS)
        # Behind the last-resort guard: an input the checks miss is dropped and counted.
        self.create_subscription(Odometry, "odom",
                                 guard_callback(self.drops, "odom", self._on_odom),
                                 qos.SENSOR_SUB, callback_group=io_group)
        self.create_subscription(Image, "camera/depth/image_raw",
                                 guard_callback(self.drops, "depth image", self._on_depth),
                                 qos.SENSOR_SUB, callback_group=io_group)
        self.create_subscription(CameraInfo, "camera/camera_info",
                                 guard_callback(self.drops, "camera_info", self._on_info),
                                 qos.SENSOR_SUB, callback_group=io_group)
        self.create_timer(self.config.period, self._on_tick, callback_group=io_group)
        self.create_service(ExecuteAction, "base_controller/execute", self._on_execute,
                            callback_group=ReentrantCallbackGroup())
        io = follow.BaseIO(
            now=self._now, odom=lambda: [(o.stamp, o.pose) for o in self._odom],
            clearance=self._current_clearance, publish=self._publish,
            rest=lambda: (self.config, self._settle_timeout, self._frame_timeout),
            busy=lambda: self._run is not None)
        self._follow = follow.FollowPathAction(self, io, self.drops, odom_frame, follower,
                                               float(feedback), io_group)
        p.seal()
        self.get_logger().info(
            f"base_controller ready: {self.config.control_rate:.0f} Hz, safety distance "
            f"{self.config.safety_distance:.2f} m")

    def _set_timeouts(self, values: tuple[float, ...]) -> None:
        self._depth_timeout, self._settle_timeout, self._frame_timeout = values

    # -- inputs -----------------------------------------------------------------------
    def _on_odom(self, msg: Odometry) -> None:
        try:
            t = pose_to_matrix(msg.pose.pose)
        except ConversionError as err:
            self.drops.drop("bad_odom", str(err))
            return
        stamp = stamp_to_seconds(msg.header.stamp)
        if not self._plausible_stamp("odom", stamp):
            return
        if self._odom and stamp < self._odom[-1].stamp:
            if self._odom[-1].stamp - stamp <= self._stamps.max_backwards:
                self.drops.drop("odom_out_of_order", f"stamp {stamp:.3f} s")
                return
            # Far back: the driver's time began again (restart); the history is void.
            self.get_logger().warn(
                f"odom time went back from {self._odom[-1].stamp:.3f} s to {stamp:.3f} s: "
                "odometry history cleared", throttle_duration_sec=5.0)
            self._odom.clear()
        pose = Pose2D(float(t[0, 3]), float(t[1, 3]), yaw_of(t))
        self._odom.append(OdomSample(stamp, pose, msg.pose.pose))

    def _on_info(self, msg: CameraInfo) -> None:
        try:
            self._intrinsics = camera_info_to_intrinsics(msg)
        except ConversionError as err:
            self.drops.drop("bad_camera_info", str(err))

    def _on_depth(self, msg: Image) -> None:
        if self._intrinsics is None:
            self.drops.drop("no_camera_info", "depth before camera_info")
            return
        try:
            depth = depth_to_metres(msg)
            gap = forward_clearance(depth, self._intrinsics, self.corridor)
        except (ConversionError, ValueError) as err:
            self.drops.drop("bad_depth", str(err))
            return
        stamp = stamp_to_seconds(msg.header.stamp)
        if not self._plausible_stamp("depth", stamp):
            return
        self._clearance = Clearance(gap, stamp, self._pose_at(stamp))
        self._follow.on_depth(stamp, msg.header.stamp)
        run = self._run
        if (run is not None and run.phase is Phase.WAITING_FRAME and run.frame_stamp is None
                and stamp >= run.rest_stamp):
            run.frame_stamp = msg.header.stamp

    def _plausible_stamp(self, what: str, stamp: float) -> bool:
        """False (and a counted drop) for a stamp before the epoch or more than
        ``max_future_stamp`` ahead of the node's clock (unchecked while it reads 0)."""
        now = self._now()
        if stamp < 0.0 or ahead_of_clock(round(stamp * 1e9), round(now * 1e9),
                                         round(self._stamps.max_future * 1e9)):
            self.drops.drop(f"{what}_bad_stamp", f"stamp {stamp:.3f} s, clock {now:.3f} s")
            return False
        return True

    def _pose_at(self, stamp: float) -> Pose2D | None:
        """The newest odometry pose not newer than ``stamp`` (the oldest one if none)."""
        for sample in reversed(self._odom):
            if sample.stamp <= stamp:
                return sample.pose
        return self._odom[0].pose if self._odom else None

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _current_clearance(self, now: float, pose: Pose2D) -> float:
        """The last frame's gap carried to ``pose``; NaN (unknown) if too old or absent."""
        c = self._clearance
        if c is None or c.pose is None or now - c.stamp > self._depth_timeout:
            return math.nan
        return propagate_clearance(c.gap, c.pose, pose)

    # -- service ----------------------------------------------------------------------
    async def _on_execute(
        self, request: ExecuteAction.Request, response: ExecuteAction.Response
    ) -> ExecuteAction.Response:
        if self._run is not None or self._follow.active:
            self._answer(response, ActionReply(False, "busy: another action or a "
                                               "follow_path goal is running"))
            return response
        try:
            outcome = await self._execute(request.action)
        except Exception as err:  # a bug must neither kill the executor nor move the base
            self.get_logger().error(f"execute failed: {err!r}")
            self._run = None
            self._publish(0.0, 0.0)
            outcome = ActionReply(False, f"internal error: {err}")
        self._answer(response, outcome)
        return response

    async def _execute(self, action: int) -> ActionReply:
        now = self._now()
        odom = self._odom[-1] if self._odom else None
        if odom is None:
            self._publish(0.0, 0.0)
            return ActionReply(False, "no odometry received on 'odom'")
        pose = odom.pose
        self.controller.config = self.config  # a running action keeps the one it began with
        first = self.controller.begin(action, pose, now, odom.stamp,
                                      self._current_clearance(now, pose))
        future = Future(executor=self.executor)
        if first.terminal:
            self._publish(0.0, 0.0)
            if first.state not in (ControlState.DONE, ControlState.BLOCKED):
                return ActionReply(False, first.message)
            run = Run(future, Phase.SETTLING, now, result=first)
        else:
            run = Run(future, Phase.DRIVING, now)
        self._run = run
        outcome: ActionReply = await future
        return outcome

    def _answer(self, response: ExecuteAction.Response, outcome: ActionReply) -> None:
        if outcome.success:
            self.step_count += 1
        response.success = outcome.success
        response.message = outcome.message
        response.collided = outcome.collided
        response.step_count = self.step_count
        if self._odom:
            response.pose = self._odom[-1].msg_pose
        response.camera_tilt = 0.0
        if outcome.stamp is not None:
            response.stamp = outcome.stamp

    # -- control loop -----------------------------------------------------------------
    def _on_tick(self) -> None:
        run = self._run
        if run is None:
            self._follow.tick(self._now())
            return
        try:
            self._advance(run, self._now())
        except Exception as err:  # any bug here must still stop the base
            self.get_logger().error(f"control loop failed: {err!r}")
            self._publish(0.0, 0.0)
            self._finish(run, ActionReply(False, f"internal error: {err}"))

    def _advance(self, run: Run, now: float) -> None:
        if run.phase is Phase.DRIVING:
            odom = self._odom[-1]
            command = self.controller.update(now, odom.pose, odom.stamp,
                                             self._current_clearance(now, odom.pose))
            self._publish(command.vx, command.wz)
            if not command.terminal:
                return
            if command.state not in (ControlState.DONE, ControlState.BLOCKED):
                self._finish(run, ActionReply(False, command.message))
                return
            run.result, run.phase, run.since = command, Phase.SETTLING, now
            return
        self._publish(0.0, 0.0)  # keeps a driver with a command watchdog stopped
        if run.phase is Phase.SETTLING:
            samples = [(s.stamp, s.pose) for s in list(self._odom)[-16:]]
            config = self.controller.config  # the running action's
            fresh = bool(samples) and now - samples[-1][0] <= config.odom_timeout
            if fresh and is_at_rest(samples, config):
                run.phase, run.since, run.rest_stamp = Phase.WAITING_FRAME, now, samples[-1][0]
            elif now - run.since > self._settle_timeout:
                self._finish(run, ActionReply(False, "the base did not come to rest within "
                                          f"{self._settle_timeout:.1f} s"))
            return
        assert run.result is not None
        if run.frame_stamp is not None:
            blocked = run.result.state is ControlState.BLOCKED
            self._finish(run, ActionReply(True, run.result.message, blocked, run.frame_stamp))
        elif now - run.since > self._frame_timeout:
            self._finish(run, ActionReply(False, f"{run.result.message}, but no depth frame came "
                                      f"within {self._frame_timeout:.1f} s of rest"))

    def _finish(self, run: Run, outcome: ActionReply) -> None:
        self._run = None
        if not outcome.success:
            self.get_logger().warn(f"action failed: {outcome.message}")
        run.future.set_result(outcome)

    def _publish(self, vx: float, wz: float) -> None:
        msg = Twist()
        msg.linear.x = float(vx)
        msg.angular.z = float(wz)
        self._pub_cmd.publish(msg)

    def destroy_node(self) -> None:
        """Stop the base before going: fail a pending request, publish a zero Twist and
        wait (briefly) until the driver has it."""
        run = self._run
        if run is not None:
            self._finish(run, ActionReply(False, "base_controller is shutting down"))
        self._follow.shutdown()
        try:
            self._publish(0.0, 0.0)
            self._pub_cmd.wait_for_all_acked(Duration(seconds=1.0))
        except Exception as err:  # a dead context cannot publish; say so, do not mask exit
            self.get_logger().error(f"could not send the final zero Twist: {err!r}")
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run oval_ros base_controller``. run_node keeps the context up
    until after destroy_node(), so the final zero Twist goes out on every stop signal."""
    run_node(BaseControllerNode, args)
