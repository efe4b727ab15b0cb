"""The navigation node's continuous mode: motions to the base's path follower.

The goal runner asks for a :class:`~oval_ros.navigation.motion.Motion` (a map-frame path and
a turn in place); :class:`MotionLink` ties its path to odometry at the decision's frame
(:class:`~oval_ros.navigation.odom_link.OdomLink`, from the ``odom`` topic) and sends it as
a ``FollowPath`` goal. A newer motion is sent as a new goal, which the base takes over
without stopping; only the newest goal's result reaches the runner (a preempted one's is
ignored). :meth:`MotionLink.stop` cancels the goal in flight (the base commands zero).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from functools import partial

import numpy as np
from nav_msgs.msg import Odometry
from oval_interfaces.action import FollowPath
from rclpy.action import ActionClient
from rclpy.action.client import ClientGoalHandle
from rclpy.callback_groups import CallbackGroup
from rclpy.node import Node
from rclpy.task import Future
from std_msgs.msg import Header

from oval_ros import qos
from oval_ros import ros_convert as rc
from oval_ros.navigation.goal_runner import GoalRunner, MotionAnswer
from oval_ros.navigation.motion import Motion
from oval_ros.navigation.odom_link import OdomLink
from oval_ros.node_kit.common import DropCounter, guard_callback

_ENDED = {FollowPath.Result.ARRIVED: "arrived", FollowPath.Result.BLOCKED: "blocked"}


class MotionLink:
    """Odometry in, FollowPath goals out, results to the runner that sent them."""

    def __init__(self, node: Node, action: str, lock: threading.RLock, drops: DropCounter,
                 advance: Callable[[], None], reliable: bool, group: CallbackGroup) -> None:
        self._node, self._action, self._lock = node, action, lock
        self._drops, self._advance = drops, advance
        self.odom = OdomLink()
        self._odom_frame = ""
        self._client = ActionClient(node, FollowPath, action, callback_group=group)
        node.create_subscription(Odometry, "odom", guard_callback(drops, "odom", self._on_odom),
                                 qos.sensor_subscription(reliable), callback_group=group)
        self._sent = 0  # the newest goal's number
        self._current = 0  # the goal whose result counts (0: none, stopped)
        self._handle: ClientGoalHandle | None = None

    def _on_odom(self, msg: Odometry) -> None:
        try:
            sample = rc.odometry_to_sample(msg)
        except rc.ConversionError as err:
            self._drops.drop("odom", str(err))
            return
        with self._lock:
            self._odom_frame = msg.header.frame_id
            if not self.odom.add(sample).accepted:
                self._drops.drop("odom", "a sample older than every one kept, or a duplicate")

    def send(self, runner: GoalRunner, motion: Motion) -> None:
        """Send ``motion`` for ``runner`` (a failure is answered to it at once)."""
        assert runner.decision is not None
        stamp, base = runner.decision
        points = np.array(motion.path, dtype=np.float64).reshape(-1, 2)
        in_odom = self.odom.to_odom(points, stamp, base) if len(points) else points
        if isinstance(in_odom, str):
            runner.on_motion_answer(MotionAnswer(False, in_odom))
            return
        if not self._client.server_is_ready():
            runner.on_motion_answer(MotionAnswer(False, f"{self._action} is not available"))
            return
        header = Header(stamp=rc.ns_to_stamp(stamp), frame_id=self._odom_frame)
        goal = FollowPath.Goal(path=rc.points_to_path(in_odom, header), spin=motion.spin,
                               spin_speed=motion.spin_speed)
        self._sent += 1
        self._current = self._sent
        future = self._client.send_goal_async(goal)
        future.add_done_callback(guard_callback(
            self._drops, "follow_path goal", partial(self._on_accepted, runner, self._sent)))

    def stop(self) -> None:
        """Cancel the goal in flight, if any (its result is ignored); one still awaiting
        acceptance is cancelled once accepted."""
        self._current = 0
        handle, self._handle = self._handle, None
        if handle is not None:
            handle.cancel_goal_async()

    def _on_accepted(self, runner: GoalRunner, number: int, future: Future) -> None:
        handle: ClientGoalHandle | None = future.result()
        with self._lock:
            if number != self._current:
                # Superseded, which the base preempts by itself, or stopped meanwhile.
                if self._current == 0 and number == self._sent and handle is not None \
                        and handle.accepted:
                    handle.cancel_goal_async()
                return
            if handle is None or not handle.accepted:
                runner.on_motion_answer(MotionAnswer(False, f"{self._action} rejected the "
                                                     "path (see the base controller's log)"))
                self._advance()
                return
            self._handle = handle
        handle.get_result_async().add_done_callback(guard_callback(
            self._drops, "follow_path result", partial(self._on_result, runner, number)))

    def _on_result(self, runner: GoalRunner, number: int, future: Future) -> None:
        response = future.result()
        with self._lock:
            if number != self._current:
                return
            self._handle, self._current = None, 0
            result = response.result
            ended = _ENDED.get(result.outcome)
            if ended is None:
                answer = MotionAnswer(False, f"{self._action} ended the path: "
                                      f"{result.message or result.outcome}")
            else:
                answer = MotionAnswer(True, ended, result.outcome == FollowPath.Result.BLOCKED,
                                      rc.stamp_to_ns(result.stamp))
            runner.on_motion_answer(answer)
            self._advance()
