"""The navigation node's subscriptions: each message converted, then taken into the
:class:`~oval_ros.navigation.navigator.Navigator` under the node's lock, and the running
goal's runner asked to act on it.

What the conversion refuses (:class:`~oval_ros.ros_convert.ConversionError`) is counted
and dropped with its reason, as is a camera pose in another frame than ``map_frame``;
every callback is behind the last-resort guard (:func:`~oval_ros.node_kit.common.
guard_callback`). Input stamps are checked against the node's clock (/clock with
use_sim_time; 0 before the first /clock).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any, TypeVar

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid
from oval_interfaces.msg import Detections, FrontierArray, MemoryEntryArray
from rclpy.callback_groups import CallbackGroup
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image

from oval_ros import qos
from oval_ros import ros_convert as rc
from oval_ros.navigation.goal_runner import CameraPose
from oval_ros.navigation.navigator import Navigator
from oval_ros.node_kit.common import DropCounter, guard_callback

T = TypeVar("T")


class NavigationInputs:
    """Subscribes the navigation node's inputs (see the module docstring)."""

    def __init__(self, node: Node, nav: Navigator, lock: threading.RLock,
                 drops: DropCounter, advance: Callable[[], None], map_frame: str) -> None:
        self._node, self._nav, self._lock = node, nav, lock
        self._drops, self._advance, self._map_frame = drops, advance, map_frame
        self._take_pose = self._input(lambda m: CameraPose.from_matrix(
            rc.pose_to_matrix(m.pose)), "bad_pose", nav.frames.add_pose)

    def subscribe(self, reliable: bool, colour: bool, group: CallbackGroup) -> None:
        """Subscribe every input (the colour image only with ``colour``)."""
        nav, frames = self._nav, self._nav.frames
        sensor_qos = qos.sensor_subscription(reliable)
        inputs: list[tuple[type, str, Callable[[Any], None], Any]] = [
            (OccupancyGrid, "map", self._input(rc.msg_to_occupancy, "bad_map", nav.take_map),
             qos.LATCHED),
            (FrontierArray, "frontiers",
             self._input(rc.msg_to_frontiers, "bad_frontiers", nav.take_frontiers),
             qos.LATCHED),
            (MemoryEntryArray, "memory/entries", self._on_memory, qos.LATCHED),
            (MemoryEntryArray, "memory/changes", self._on_memory, qos.CHANGES),
            (Detections, "detections",
             self._input(rc.msg_to_detections, "bad_detections", frames.add_detections),
             sensor_qos),
            (PoseStamped, "camera/pose", self._on_pose, sensor_qos),
            (CameraInfo, "camera/camera_info", self._input(
                rc.camera_info_to_intrinsics, "bad_camera_info",
                lambda _, k, __: frames.set_camera(k.width, k.height)), sensor_qos)]
        if colour:
            inputs.append((Image, "camera/color/image_raw",
                           self._input(rc.color_to_rgb, "bad_image", frames.add_rgb),
                           sensor_qos))
        for cls, topic, callback, profile in inputs:
            self._node.create_subscription(
                cls, topic, guard_callback(self._drops, topic, callback), profile,
                callback_group=group)

    def _clock_ns(self) -> int:
        return int(self._node.get_clock().now().nanoseconds)

    def _input(self, convert: Callable[[Any], T], reason: str,
               take: Callable[[int, T, int], object]) -> Callable[[Any], None]:
        """A callback: the message converted (a ConversionError drops it as ``reason``),
        taken with its stamp and the node's clock, then the runner acts."""
        def callback(msg: Any) -> None:
            try:
                value = convert(msg)
            except rc.ConversionError as err:
                self._drops.drop(reason, str(err))
                return
            with self._lock:
                take(rc.stamp_to_ns(msg.header.stamp), value, self._clock_ns())
                self._advance()
        return callback

    def _on_memory(self, msg: MemoryEntryArray) -> None:
        update, errors = rc.msg_to_update(msg)
        for why in errors:
            self._drops.drop("bad_entry", why)
        with self._lock:
            if self._nav.take_memory(update, self._clock_ns()):
                self._advance()

    def _on_pose(self, msg: PoseStamped) -> None:
        if msg.header.frame_id != self._map_frame:
            self._drops.drop("wrong_frame", f"camera pose in {msg.header.frame_id!r}")
        else:
            self._take_pose(msg)
