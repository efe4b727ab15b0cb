"""``sim_detection_server`` node: a stand-in for a GPU detection model in a rehearsal.

Subscribes what ``sim_bridge`` publishes with ``outputs: drivers``: colour
(``camera/color/image_raw``), depth (``camera/depth/image_raw``) and the evaluator's ground
truth (``evaluation/segmentation/image_raw``, stamped like the colour frame, and the latched
``evaluation/segmentation_classes``), and answers the HTTP detection contract of
:mod:`sim_bridge.detection_server` on 127.0.0.1:``port`` from those frames, with latency and
fault injection. A robot never runs this node: it is the evaluator's model.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from oval_interfaces.msg import SegmentationClasses
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import Image

from oval_ros import qos
from oval_ros.node_kit.common import DropCounter, guard_callback, run_node
from oval_ros.node_kit.runtime_params import QOS_FIXED, check_declared, fixed
from oval_ros.ros_convert import (
    ConversionError,
    color_to_rgb,
    depth_to_metres,
    image_to_numpy,
    stamp_to_ns,
)
from sim_bridge.detection_server import (
    DetectionHttpServer,
    DetectionService,
    FrameStore,
    Injection,
    instance_table,
)
from sim_bridge.labeller import AutoLabeller, InstanceInfo, LabellerConfig, load_vocabulary

# Read-only: a rehearsal's labels and faults are seeded at start, so it can be repeated.
PORT = "the HTTP server binds it at start"
LABELLER = "the labeller's seeded noise streams are built with it at start"
STORE = "the frame store is built with it at start"
INJECTION = "the seeded fault injection is built with it at start"
REPORT = "the report timer is made at start"


class SimDetectionServer(Node):
    """Thin adapter around :class:`sim_bridge.detection_server.DetectionService`."""

    def __init__(self) -> None:
        super().__init__("sim_detection_server")
        port = fixed(self, "port", 0, "TCP port on 127.0.0.1 (0: any free port, logged; the "
                     "rehearsal pins one its detector posts to)", PORT,
                     0, 65535)
        seed = fixed(self, "seed", 0, "labeller noise seed (per-frame streams)", LABELLER, 0,
                     2**31 - 1)
        noise = fixed(self, "noise_scale", 1.0, "multiplier of every error rate (0 = "
                      "perfect)", LABELLER, 0.0, 5.0)
        vocab_file = fixed(self, "vocabulary_file", "", "YAML vocabulary of wordings per "
                           "category ('' = built-in)", LABELLER)
        capacity = fixed(self, "buffer_frames", 50, "recent frames answerable", STORE, 1, 1000)
        slop = fixed(self, "depth_slop", 0.05, "largest gap between a colour frame's and "
                     "its depth frame's stamps (s)", STORE, 0.0, 1.0)
        injection = Injection(
            latency=fixed(self, "latency", 0.0, "delay of every answer (s)", INJECTION, 0.0, 30.0),
            latency_jitter=fixed(self, "latency_jitter", 0.0, "uniform extra delay in "
                                 "[0, jitter] (s)", INJECTION, 0.0, 30.0),
            error_rate=fixed(self, "error_rate", 0.0, "probability of an HTTP 500", INJECTION, 0.0,
                             1.0),
            timeout_rate=fixed(self, "timeout_rate", 0.0, "probability of a hang of "
                               "hang_time", INJECTION, 0.0, 1.0),
            garbage_rate=fixed(self, "garbage_rate", 0.0, "probability of a non-JSON 200",
                               INJECTION, 0.0, 1.0),
            hang_time=fixed(self, "hang_time", 10.0, "an injected hang (s): longer than the "
                            "client's timeout", INJECTION, 0.0, 300.0),
            seed=fixed(self, "injection_seed", 0, "seed of latency jitter and faults",
                       INJECTION, 0, 2**31 - 1),
        )
        sensor_qos = qos.sensor_subscription(fixed(
            self, "reliable_sensors", False, "receive sensor streams reliably (reproducible "
            "runs) instead of best effort (REP 2003)", QOS_FIXED))
        report_period = fixed(self, "report_period", 10.0, "log served/failed counts this "
                              "often when they changed (s)", REPORT, 0.1, 3600.0)

        self.labeller = AutoLabeller(
            load_vocabulary(vocab_file or None), LabellerConfig(noise_scale=noise), seed)
        self.store = FrameStore(capacity, round(slop * 1e9))
        self.drops = DropCounter(self)
        self._instances: dict[int, InstanceInfo] = {}
        self.service = DetectionService(self.store, self.labeller, injection, self._log)
        self._reported = (0, 0)
        self._unpaired = 0

        def sub(topic: str, kind: type, callback: Callable[[Any], None],
                profile: QoSProfile) -> None:
            # Behind the last-resort guard: an input the checks miss is dropped and counted.
            self.create_subscription(kind, topic, guard_callback(self.drops, topic, callback),
                                     profile)

        sub("camera/color/image_raw", Image, self._on_color, sensor_qos)
        sub("evaluation/segmentation/image_raw", Image, self._on_segmentation, sensor_qos)
        sub("camera/depth/image_raw", Image, self._on_depth, sensor_qos)
        sub("evaluation/segmentation_classes", SegmentationClasses, self._on_classes,
            qos.LATCHED)
        self.create_timer(report_period, guard_callback(self.drops, "report", self._report))
        check_declared(self)
        self.http = DetectionHttpServer(self.service, port)
        self.get_logger().info(f"serving POST http://127.0.0.1:{self.http.port}/detect")

    def _log(self, level: str, text: str) -> None:
        logger = self.get_logger()
        (logger.warn if level == "warn" else logger.info)(text)

    def _report(self) -> None:
        counts = self.service.snapshot()
        if counts != self._reported:
            self._reported = counts
            self.get_logger().info(f"{counts[0]} requests served, {counts[1]} failed")

    def _on_classes(self, msg: SegmentationClasses) -> None:
        try:
            instances, bad_ids, unknown = instance_table(
                msg.ids, msg.categories, msg.color_names, self.labeller.vocabulary)
        except ValueError as err:
            self.drops.drop("bad_classes", str(err))
            return
        if bad_ids or unknown:
            self.drops.drop("bad_classes", f"{bad_ids} ids out of range and {unknown} "
                            "categories outside the vocabulary left out")
        self._instances = instances
        self.store.clear()

    def _on_depth(self, msg: Image) -> None:
        try:
            depth = depth_to_metres(msg)
        except ConversionError as err:
            self.drops.drop("bad_image", str(err))
            return
        self.store.add_depth(stamp_to_ns(msg.header.stamp), depth)

    def _on_color(self, msg: Image) -> None:
        try:
            self.store.add_color(stamp_to_ns(msg.header.stamp), color_to_rgb(msg))
        except ValueError as err:  # ConversionError, or colour and segmentation sizes
            self.drops.drop("bad_image", str(err))
        self._count_unpaired()

    def _on_segmentation(self, msg: Image) -> None:
        if not self._instances:
            self.drops.drop("no_classes", "no evaluation/segmentation_classes received yet")
            return
        try:
            seg = image_to_numpy(msg, ("32SC1",)).astype(np.int32, copy=False)
            self.store.add_segmentation(stamp_to_ns(msg.header.stamp), seg, self._instances)
        except ValueError as err:
            self.drops.drop("bad_image", str(err))
        self._count_unpaired()

    def _count_unpaired(self) -> None:
        while self._unpaired < self.store.unpaired:
            self._unpaired += 1
            self.drops.drop("unpaired", "a colour or segmentation frame whose other half "
                            "never came")

    def destroy_node(self) -> None:
        """Stop the HTTP server (releasing hung requests) before the node goes."""
        self.http.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run oval_ros sim_detection_server``."""
    run_node(SimDetectionServer, args)
