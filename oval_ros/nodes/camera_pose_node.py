"""``camera_pose`` node: ``camera/pose`` on a real robot, from odometry and a localiser.

For every depth frame it publishes ``camera/pose`` (geometry_msgs/PoseStamped: the camera
*optical* frame in ``map_frame``, stamped with exactly that frame's stamp) and ``pose``
(``base_link`` in ``map_frame``, the same stamp); mapping, memory and navigation match them
to the frame by stamp. The pose is the odometry interpolated at the frame's stamp
(:mod:`oval_ros.localisation.pose_track`), corrected by the localiser when ``source`` is
``localisation``, composed with the camera mount of the ``robot.*`` parameters.

Inputs:
- ``odom`` (nav_msgs/Odometry, ``odom_frame`` -> ``base_frame``, REP 105; best effort);
- ``localisation_pose`` (geometry_msgs/PoseWithCovarianceStamped in ``map_frame``: AMCL's
  ``amcl_pose``, slam_toolbox's ``pose``; reliable, depth 10), with ``source:
  localisation`` only. Those publish only when they update: the node answers nothing until
  the first one after its start has been matched to odometry;
- the frames' stamps: ``camera/camera_info`` by default (``stamp_source: camera_info``),
  which a depth driver publishes with each depth image's stamp and which costs a few hundred
  bytes instead of the image; ``stamp_source: depth`` follows ``camera/depth/image_raw``
  instead, for a driver whose camera_info is not stamped per frame.

A frame newer than the newest odometry waits (at most ``max_pending`` frames) until
odometry covers it; after ``wait_timeout`` it is extrapolated by at most
``max_extrapolation`` with the last velocity, else refused. Refused and counted
(DropCounter, by reason): odometry or localiser poses in other frames than the parameters
say, non-finite values or non-unit quaternions, stamps ahead of the node's clock by more
than ``max_future_stamp``, frames older than the odometry kept or in a gap of it.

``use_tf`` (real Jazzy with tf2_ros; the PyPI wheels have none, so it is untested here):
the pose is looked up in TF, ``map_frame`` -> ``camera_frame`` and -> ``base_frame`` at the
frame's stamp, instead of being computed from ``odom`` and ``localisation_pose`` (which are
then not subscribed); TF does not extrapolate, so a frame TF cannot answer within
``wait_timeout`` is refused.

Parameters (:mod:`oval_ros.node_kit.runtime_params`): the odometry gap, extrapolation,
time-restart and pending limits apply from the next input; frames, sources, buffer size,
the wait timer and the subscriptions are read-only.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, replace
from functools import partial
from typing import Any

from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.time import Time as RclpyTime
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from oval_ros import qos
from oval_ros.geometry import FloatArray
from oval_ros.localisation.pose_track import (
    NS,
    Insert,
    Lookup,
    PoseSample,
    PoseTracker,
    Status,
    TrackConfig,
)
from oval_ros.node_kit.common import DropCounter, guard_callback, run_node
from oval_ros.node_kit.robot_params import declare_robot
from oval_ros.node_kit.runtime_params import QOS_FIXED, SHARED_FRAMES, RuntimeParameters, fixed
from oval_ros.node_kit.stamp_params import declare_max_future
from oval_ros.ros_convert import (
    ConversionError,
    matrix_to_pose,
    ns_to_stamp,
    odometry_to_sample,
    pose_with_covariance_to_sample,
    stamp_to_ns,
    transform_to_matrix,
)
from oval_ros.stamp_guard import ahead_of_clock

try:  # tf2_ros ships with ROS 2 Jazzy, not with the PyPI wheels.
    from tf2_ros import Buffer as TfBuffer
    from tf2_ros import TransformListener
except ImportError:  # pragma: no cover - depends on the install
    TfBuffer = TransformListener = None

SOURCES = ("odometry", "localisation")
STAMP_TOPICS = {"camera_info": (CameraInfo, "camera/camera_info"),
                "depth": (Image, "camera/depth/image_raw")}
# Stamps already answered, remembered to refuse a frame delivered twice.
ANSWERED_HISTORY = 64
NEXT_INPUT = "applies from the next input"
# Parameter name -> TrackConfig field, settable at runtime.
TRACK_RUNTIME = {"max_odom_gap": "max_gap", "max_extrapolation": "max_extrapolation",
                 "max_backwards_stamp": "max_backwards",
                 "pending_corrections": "pending_corrections"}


def track_config(base: TrackConfig, v: Mapping[str, Any]) -> TrackConfig:
    """``base`` with the runtime limits of ``v`` (ValueError when they contradict)."""
    return replace(base, **{field: v[name] for name, field in TRACK_RUNTIME.items()})


@dataclass(frozen=True)
class Pending:
    """A frame waiting for odometry (or TF) to cover its stamp."""

    stamp_ns: int
    since: float  # time.monotonic() at arrival: the wait is transport latency, wall time


class CameraPoseNode(Node):
    """Thin adapter around :class:`oval_ros.localisation.pose_track.PoseTracker`."""

    def __init__(self) -> None:
        super().__init__("camera_pose")
        robot = declare_robot(self)
        source = fixed(self, "source", "odometry", "'odometry': map = odom (no localiser); "
                       "'localisation': odometry corrected by localisation_pose",
                       "it decides what is subscribed")
        if source not in SOURCES:
            raise ValueError(f"parameter source must be one of {SOURCES}, got {source!r}")
        stamp_source = fixed(self, "stamp_source", "camera_info", "whose stamps are the "
                             "depth frames': 'camera_info' (small) or 'depth' (the image)",
                             "it decides what is subscribed")
        if stamp_source not in STAMP_TOPICS:
            raise ValueError(f"parameter stamp_source must be one of {tuple(STAMP_TOPICS)}, "
                             f"got {stamp_source!r}")
        self._map_frame = fixed(self, "map_frame", "map", "frame of the published poses "
                                "and of localisation_pose (REP 105)", SHARED_FRAMES)
        self._odom_frame = fixed(self, "odom_frame", "odom", "header.frame_id odometry "
                                 "must have (REP 105)", SHARED_FRAMES)
        self._base_frame = fixed(self, "base_frame", "base_link", "child_frame_id "
                                 "odometry must have; the base frame looked up in TF",
                                 SHARED_FRAMES)
        self._camera_frame = fixed(self, "camera_frame", "camera_color_optical_frame",
                                   "the camera optical frame looked up in TF (use_tf only)",
                                   SHARED_FRAMES)
        d = TrackConfig()
        base = TrackConfig(capacity=fixed(self, "odom_buffer", d.capacity, "odometry samples "
                                          "kept (at 50 Hz, 500 are 10 s)", "the buffer is "
                                          "sized at start", 2, 100000))
        p = self._params = RuntimeParameters(self)
        p.declare("max_odom_gap", d.max_gap, "no interpolation between odometry samples "
                  "farther apart (s)", 0.001, 10.0, NEXT_INPUT)
        p.declare("max_extrapolation", d.max_extrapolation, "a frame newer than the newest "
                  "odometry by more is refused (s); at most max_odom_gap", 0.0, 10.0,
                  NEXT_INPUT)
        p.declare("max_backwards_stamp", d.max_backwards, "odometry further behind the "
                  "newest means its time began again: history cleared (s)", 0.001, 3600.0,
                  NEXT_INPUT)
        p.declare("pending_corrections", d.pending_corrections, "localiser poses waiting "
                  "for odometry to cover their stamp", 1, 1000, NEXT_INPUT)
        config = p.bind(TRACK_RUNTIME, partial(track_config, base), self._set_track)
        self._wait_timeout = fixed(self, "wait_timeout", 0.1, "a frame newer than the "
                                   "odometry waits this long before it is extrapolated "
                                   "or refused (s)", "the wait timer's period is set from "
                                   "it at start", 0.0, 10.0)
        self._max_pending = p.declare("max_pending", 10, "frames waiting for odometry; the "
                                      "oldest is refused beyond", 1, 1000, NEXT_INPUT)
        p.bind(["max_pending"], lambda v: int(v["max_pending"]),
               partial(setattr, self, "_max_pending"))
        self._future_ns = round(declare_max_future(self) * NS)
        reliable = fixed(self, "reliable_sensors", False, "receive odom and the stamps "
                         "reliably (reproducible runs) instead of best effort (REP 2003)",
                         QOS_FIXED)
        use_tf = fixed(self, "use_tf", False, "look the poses up in TF (a real Jazzy with "
                       "tf2_ros) instead of computing them from odom",
                       "it decides what is subscribed")

        self.drops = DropCounter(self)
        self.tracker = PoseTracker(config, robot, localisation=source == "localisation")
        self._pending: deque[Pending] = deque()
        self._answered: deque[int] = deque(maxlen=ANSWERED_HISTORY)
        self.extrapolated = 0
        self._pub_camera = self.create_publisher(PoseStamped, "camera/pose", qos.SENSOR_PUB)
        self._pub_base = self.create_publisher(PoseStamped, "pose", qos.SENSOR_PUB)
        sensor_qos = qos.sensor_subscription(reliable)
        self._tf_buffer = None
        if use_tf:
            if TfBuffer is None:
                raise RuntimeError("use_tf needs tf2_ros (a ROS 2 Jazzy install); the PyPI "
                                   "wheels have none: set use_tf false")
            self._tf_buffer = TfBuffer()
            self._tf_listener = TransformListener(self._tf_buffer, self)
        else:
            self.create_subscription(Odometry, "odom",
                                     guard_callback(self.drops, "odom", self._on_odom),
                                     sensor_qos)
            if self.tracker.localisation:
                self.create_subscription(
                    PoseWithCovarianceStamped, "localisation_pose",
                    guard_callback(self.drops, "localisation_pose", self._on_localisation),
                    qos.COMMANDS)
        cls, topic = STAMP_TOPICS[stamp_source]
        self.create_subscription(cls, topic, guard_callback(self.drops, topic, self._on_frame),
                                 sensor_qos)
        # A steady clock: the wait is for odometry in transit, which /clock does not pace.
        self.create_timer(max(0.005, self._wait_timeout / 4.0),
                          guard_callback(self.drops, "wait timer", self._on_tick),
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        p.seal()
        self.get_logger().info(
            f"camera_pose ready: {'tf' if use_tf else source}, stamps of {topic}, "
            f"max_extrapolation {config.max_extrapolation:g} s")

    def _set_track(self, config: TrackConfig) -> None:
        self.tracker.reconfigure(config)

    # -- inputs -----------------------------------------------------------------------
    def _on_odom(self, msg: Odometry) -> None:
        if msg.header.frame_id != self._odom_frame or msg.child_frame_id != self._base_frame:
            self.drops.drop("wrong_frame", f"odometry {msg.header.frame_id!r} -> "
                            f"{msg.child_frame_id!r}, expected {self._odom_frame!r} -> "
                            f"{self._base_frame!r}")
            return
        sample = self._sample(msg, "odom")
        if sample is None:
            return
        insert, refused = self.tracker.add_odometry(sample)
        self._refuse_corrections(refused)
        if not insert.accepted:
            self.drops.drop(f"odom_{insert.value}", f"odometry stamped "
                            f"{sample.stamp_ns / NS:.3f} s")
            return
        if insert is Insert.RESTARTED:
            self.get_logger().warn("odometry time went back: history cleared",
                                   throttle_duration_sec=5.0)
        self._retry(final=False)

    def _on_localisation(self, msg: PoseWithCovarianceStamped) -> None:
        if msg.header.frame_id != self._map_frame:
            self.drops.drop("wrong_frame", f"localisation pose in {msg.header.frame_id!r}, "
                            f"expected {self._map_frame!r}")
            return
        sample = self._sample(msg, "localisation")
        if sample is not None:
            self._refuse_corrections(self.tracker.add_localisation(sample))
            self._retry(final=False)

    def _sample(self, msg: Odometry | PoseWithCovarianceStamped, what: str
                ) -> PoseSample | None:
        try:
            sample = (odometry_to_sample(msg) if isinstance(msg, Odometry)
                      else pose_with_covariance_to_sample(msg))
        except ConversionError as err:
            self.drops.drop(f"bad_{what}", str(err))
            return None
        if self._ahead(sample.stamp_ns):
            self.drops.drop("future_stamp", f"{what} stamped "
                            f"{sample.stamp_ns / NS:.3f} s is ahead of the node's clock")
            return None
        return sample

    def _refuse_corrections(self, reasons: list[str]) -> None:
        for why in reasons:
            self.drops.drop("localisation_refused", why)

    def _on_frame(self, msg: CameraInfo | Image) -> None:
        stamp_ns = stamp_to_ns(msg.header.stamp)
        if stamp_ns < 0 or self._ahead(stamp_ns):
            self.drops.drop("future_stamp", f"frame stamped {stamp_ns / NS:.3f} s is before "
                            "the epoch or ahead of the node's clock")
            return
        if stamp_ns in self._answered or any(p.stamp_ns == stamp_ns for p in self._pending):
            self.drops.drop("duplicate_frame", f"frame stamped {stamp_ns / NS:.3f} s again")
            return
        if self._try(stamp_ns, final=False):
            return
        self._pending.append(Pending(stamp_ns, time.monotonic()))
        if len(self._pending) > self._max_pending:
            oldest = self._pending.popleft()
            self.drops.drop("pending_overflow", f"frame stamped {oldest.stamp_ns / NS:.3f} s: "
                            f"{self._max_pending} frames wait for odometry")

    def _on_tick(self) -> None:
        self._retry(final=None)

    def _ahead(self, stamp_ns: int) -> bool:
        return ahead_of_clock(stamp_ns, self.get_clock().now().nanoseconds, self._future_ns)

    # -- answering ----------------------------------------------------------------------
    def _retry(self, final: bool | None) -> None:
        """Try each waiting frame again; ``final`` None: final for those that waited
        ``wait_timeout`` (extrapolated or refused)."""
        now = time.monotonic()
        waiting: deque[Pending] = deque()
        for p in self._pending:
            last = final if final is not None else now - p.since >= self._wait_timeout
            if not self._try(p.stamp_ns, last):
                waiting.append(p)
        self._pending = waiting

    def _try(self, stamp_ns: int, final: bool) -> bool:
        """Publish the poses at ``stamp_ns`` or refuse it (True), or leave it waiting."""
        found = self._locate(stamp_ns, final)
        if found.ok:
            assert found.base is not None and found.camera is not None
            if found.status is Status.EXTRAPOLATED:
                self.extrapolated += 1
            self._publish(stamp_ns, found.base, found.camera)
            return True
        if found.status is Status.WAIT and not final:
            return False
        # A final WAIT is TF's: it had no transform at the stamp in time.
        reason = "no_transform" if found.status is Status.WAIT else found.status.value
        self.drops.drop(reason, found.reason)
        self._answered.append(stamp_ns)
        return True

    def _locate(self, stamp_ns: int, final: bool) -> Lookup:
        if self._tf_buffer is None:
            return self.tracker.lookup(stamp_ns, extrapolate=final)
        when = RclpyTime(nanoseconds=stamp_ns)
        frames = (self._camera_frame, self._base_frame)
        if not all(self._tf_buffer.can_transform(self._map_frame, f, when) for f in frames):
            return Lookup(Status.WAIT, f"tf has no {self._map_frame} -> {frames} at "
                          f"{stamp_ns / NS:.3f} s")
        camera, base = (transform_to_matrix(self._tf_buffer.lookup_transform(
            self._map_frame, f, when).transform) for f in frames)
        return Lookup(Status.INTERPOLATED, base=base, camera=camera)

    def _publish(self, stamp_ns: int, base: FloatArray, camera: FloatArray) -> None:
        header = Header(stamp=ns_to_stamp(stamp_ns), frame_id=self._map_frame)
        self._pub_camera.publish(PoseStamped(header=header, pose=matrix_to_pose(camera)))
        self._pub_base.publish(PoseStamped(header=header, pose=matrix_to_pose(base)))
        self._answered.append(stamp_ns)


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run oval_ros camera_pose``."""
    run_node(CameraPoseNode, args)
