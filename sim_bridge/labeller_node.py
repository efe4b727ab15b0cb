"""``auto_labeller`` node: the simulator's open-vocabulary detector stand-in.

Segmentation (32SC1) + depth (32FC1) frames (matched within ``sync_slop``), and the simulator's
instance-class table, in; ``detections`` (oval_interfaces/Detections, same stamp and frame)
out. A real labeller (Grounded-SAM2, Florence-2) replaces this node by publishing the same
message on the same topic.
"""

from __future__ import annotations

import numpy as np
from oval_interfaces.msg import Detections, SegmentationClasses
from rclpy.node import Node
from sensor_msgs.msg import Image

from oval_ros import qos
from oval_ros.node_kit.common import DropCounter, guard_callback, run_node
from oval_ros.node_kit.runtime_params import QOS_FIXED, check_declared, fixed
from oval_ros.node_kit.stamp_params import declare_stamp_guard, declare_sync_slop
from oval_ros.ros_convert import (
    ConversionError,
    depth_to_metres,
    detections_to_msg,
    image_to_numpy,
    stamp_to_ns,
)
from oval_ros.stamp_guard import StampGuard
from oval_ros.sync import StampSynchronizer
from sim_bridge.labeller import AutoLabeller, InstanceInfo, LabellerConfig, load_vocabulary

# Largest instance id taken from sim/segmentation_classes: the simulator numbers its objects
# from 1, and the labeller's per-id tables are as long as the largest id in a frame.
MAX_INSTANCE_ID = 65535
# Read-only: the same seed and noise give the same labels, episode for episode.
LABELLER = "the labeller's seeded noise streams are built with it at start"


class AutoLabellerNode(Node):
    """Thin adapter around :class:`sim_bridge.labeller.AutoLabeller`."""

    def __init__(self) -> None:
        super().__init__("auto_labeller")
        self._seed = fixed(self, "seed", 0, "labeller noise seed (per-frame streams)", LABELLER, 0,
                           2**31 - 1)
        noise = fixed(self, "noise_scale", 1.0, "multiplier of every error rate (0 = perfect)",
                      LABELLER, 0.0, 5.0)
        vocab_file = fixed(self, "vocabulary_file", "",
                           "YAML vocabulary of wordings per category ('' = built-in)", LABELLER)
        self.labeller = AutoLabeller(
            load_vocabulary(vocab_file or None), LabellerConfig(noise_scale=noise), self._seed)
        self._instances: dict[int, InstanceInfo] = {}
        self._known = np.zeros(0, dtype=np.int32)  # the table's ids, for masking frames
        sensor_qos = qos.sensor_subscription(fixed(
            self, "reliable_sensors", False, "receive sensor streams reliably (reproducible "
            "runs) instead of best effort (REP 2003)", QOS_FIXED))
        self.drops = DropCounter(self)
        # Guarded like the mapping and memory nodes' (oval_ros.stamp_guard): one pair stamped
        # far ahead, or a source whose time starts again, must not stop every later frame.
        self._sync = StampGuard(
            StampSynchronizer(("seg", "depth"),
                              on_discard=lambda why: self.drops.drop("unmatched_stamp", why),
                              pivot="depth", slop=declare_sync_slop(self)),
            declare_stamp_guard(self), on_refuse=lambda why: self.drops.drop("future_stamp", why),
            on_restart=lambda message: self.get_logger().warn(message, throttle_duration_sec=5.0))
        self._pub = self.create_publisher(Detections, "detections", qos.SENSOR_PUB)
        # Behind the last-resort guard: an input the checks miss is dropped and counted.
        self.create_subscription(Image, "camera/segmentation/image_raw", guard_callback(
            self.drops, "segmentation image", lambda m: self._on_image("seg", m)), sensor_qos)
        self.create_subscription(Image, "camera/depth/image_raw", guard_callback(
            self.drops, "depth image", lambda m: self._on_image("depth", m)), sensor_qos)
        self.create_subscription(SegmentationClasses, "sim/segmentation_classes", guard_callback(
            self.drops, "segmentation classes", self._on_classes), qos.LATCHED)
        check_declared(self)

    def _on_classes(self, msg: SegmentationClasses) -> None:
        if not len(msg.ids) == len(msg.categories) == len(msg.color_names):
            self.drops.drop("bad_classes", "parallel arrays of different lengths")
            return
        instances: dict[int, InstanceInfo] = {}
        bad_ids = unknown = 0
        for i, c, n in zip(msg.ids, msg.categories, msg.color_names, strict=True):
            if not 1 <= int(i) <= MAX_INSTANCE_ID:
                bad_ids += 1
            elif str(c) not in self.labeller.vocabulary.wordings:
                unknown += 1  # the labeller has no wording for it: it could not name it
            else:
                instances[int(i)] = InstanceInfo(str(c), str(n))
        if bad_ids or unknown:
            self.drops.drop("bad_classes", f"{bad_ids} ids outside 1..{MAX_INSTANCE_ID} and "
                            f"{unknown} categories outside the vocabulary left out")
        self._instances = instances
        self._known = np.array(sorted(instances), dtype=np.int32)
        self._sync.reset()

    def _on_image(self, stream: str, msg: Image) -> None:
        for frame in self._sync.add(stream, stamp_to_ns(msg.header.stamp), msg,
                                    self.get_clock().now().nanoseconds):
            self._label(frame)

    def _label(self, frame: dict[str, Image]) -> None:
        """Detections of one segmentation + depth pair, stamped like the segmentation (the
        colour image it was rendered with)."""
        try:
            seg = image_to_numpy(frame["seg"], ("32SC1",)).astype(np.int32, copy=False)
            depth = depth_to_metres(frame["depth"])
        except ConversionError as err:
            self.drops.drop("bad_image", str(err))
            return
        if seg.shape != depth.shape:
            self.drops.drop("size_mismatch", f"segmentation {seg.shape} vs depth {depth.shape}")
            return
        if not self._instances:
            self.drops.drop("no_classes", "no sim/segmentation_classes received yet")
            return
        stamp_ns = stamp_to_ns(frame["seg"].header.stamp)
        # Ids outside the table are nothing the labeller can name: background, so that an
        # id of 2**31 in a frame cannot size its per-id tables.
        seg = np.where((seg <= 0) | np.isin(seg, self._known), seg, 0)
        detections = self.labeller.label(seg, depth, self._instances, frame_key=stamp_ns)
        self._pub.publish(detections_to_msg(detections, frame["seg"].header))


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run oval_ros auto_labeller``."""
    run_node(AutoLabellerNode, args)
