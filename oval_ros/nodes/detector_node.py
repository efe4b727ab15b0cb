"""``detector`` node: colour images -> ``detections`` from an open-vocabulary model served
outside the process (an OpenAI-compatible grounding VLM, or the plain HTTP detection
contract of :mod:`oval_ros.perception.backends`; docs/detector.md).

The image callback only converts the frame and hands it to the request scheduler: at most
one request is in flight and a newer frame replaces the waiting one. Each result is
published with its own frame's header from the executor's thread (a guard condition wakes
it), so a late result still joins the frame it was computed on. The prompt is the goal's
words (from the latched ``navigation/status``) first, then the tagging vocabulary. Failed
requests and unusable boxes are refused, counted and logged; the node keeps serving.

Parameters (:mod:`oval_ros.node_kit.runtime_params`): the request's encoding, timeout and
reply handling apply from the next request, ``min_period`` from the next request start,
``vocabulary`` from the next frame; the server (backend, url, model, key) is read-only.
"""

from __future__ import annotations

import os
import queue
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from functools import partial
from typing import Any

import numpy as np
from numpy.typing import NDArray
from oval_interfaces.msg import Detections, NavigationStatus
from rclpy.node import Node
from sensor_msgs.msg import Image
from std_msgs.msg import Header

from oval_ros import qos
from oval_ros.node_kit.common import DropCounter, guard_callback, run_node
from oval_ros.node_kit.runtime_params import QOS_FIXED, RuntimeParameters, fixed
from oval_ros.perception.backends import Detector, DetectorConfig
from oval_ros.perception.boxes import DetectorReplyError, ParsedReply
from oval_ros.perception.prompts import (
    LEXICON,
    clean_term,
    expand_vocabulary,
    goal_terms,
    prompt_list,
)
from oval_ros.perception.scheduler import FinishedJob, RequestScheduler
from oval_ros.ros_convert import MAX_IMAGE_SIDE, ConversionError, color_to_rgb, detections_to_msg

NEXT_REQUEST = "applies from the next request"
SERVER = "the server is chosen at start"
# DetectorConfig fields settable at runtime: the request's encoding, timeout and reply
# handling (a new Detector from the next request).
REQUEST_FIELDS = ("timeout", "max_side", "image_format", "jpeg_quality", "box_format",
                  "default_score", "max_detections")


def vocabulary(entries: Sequence[str]) -> list[str]:
    """The expanded vocabulary parameter (ValueError for an unusable entry)."""
    bad = [e for e in entries if e.strip() and clean_term(e) is None]
    if bad:
        raise ValueError(f"vocabulary entries not usable as prompts (overlong or not "
                         f"printable): {[e[:40] for e in bad]}")
    return expand_vocabulary(entries)


@dataclass(frozen=True)
class DetectionJob:
    """One colour frame waiting for (or in) a request, with the prompts of its time."""

    header: Header
    rgb: NDArray[np.uint8]
    prompts: tuple[str, ...]


class DetectorNode(Node):
    """Thin adapter around :class:`oval_ros.perception.backends.Detector`."""

    def __init__(self) -> None:
        super().__init__("detector")
        key_env = fixed(self, "api_key_env", "OVAL_DETECTOR_API_KEY",
                        "environment variable holding the bearer key ('' or unset: none)",
                        "the key is read from the environment at start")
        server = DetectorConfig(
            backend=fixed(self, "backend", "http", "'http' (the plain detection contract) "
                          "or 'vlm' (OpenAI-compatible chat endpoint)", SERVER),
            url=fixed(self, "url", "http://127.0.0.1:8080/detect", "http: the URL posted "
                      "to; vlm: the base URL (/chat/completions is appended)", SERVER),
            model=fixed(self, "model", "", "vlm: the model name sent", SERVER),
            api_key=os.environ.get(key_env, "") if key_env else "")
        p = self._params = RuntimeParameters(self)
        p.declare("timeout", 5.0, "longest wait for the server per socket operation (s)",
                  0.1, 120.0, NEXT_REQUEST)
        p.declare("max_side", 1024, "longer image side sent (px); larger frames are "
                  "downscaled and boxes scaled back", 32, MAX_IMAGE_SIDE, NEXT_REQUEST)
        p.declare("image_format", "png", "'png' (lossless) or 'jpeg'", when=NEXT_REQUEST)
        p.declare("jpeg_quality", 90, "JPEG quality", 1, 100, NEXT_REQUEST)
        p.declare("box_format", "pixels", "vlm: coordinates of the answer's boxes: 'pixels' "
                  "(of the image as sent), 'normalized_1000' or 'normalized_1'",
                  when=NEXT_REQUEST)
        p.declare("default_score", 0.5, "vlm: score of a box the answer gives none",
                  0.0, 1.0, NEXT_REQUEST)
        p.declare("max_detections", 100, "most boxes kept per frame (the best-scored)",
                  1, 10000, NEXT_REQUEST)
        # The worker reads self._detector once per request: a swap never mixes settings.
        self._detector = p.bind(REQUEST_FIELDS, partial(self._request_config, server),
                                partial(setattr, self, "_detector"))
        min_period = p.declare("min_period", 0.0, "least time between two request starts "
                               "(s): a rate limit", 0.0, 60.0, "applies from the next "
                               "request start")
        p.declare("vocabulary", [LEXICON], f"tagging prompts sent with every frame; "
                  f"'{LEXICON}' stands for the lexicon's concept names, [''] for none",
                  when="applies from the next frame")
        self._vocabulary = p.bind(["vocabulary"], lambda v: vocabulary(v["vocabulary"]),
                                  self._set_vocabulary)
        sensor_qos = qos.sensor_subscription(fixed(
            self, "reliable_sensors", False, "receive sensor streams reliably (reproducible "
            "runs) instead of best effort (REP 2003)",
            QOS_FIXED))
        self.drops = DropCounter(self)
        self._prompts = prompt_list((), self._vocabulary)
        self._goal: tuple[str, ...] = ()
        self._results: queue.SimpleQueue[FinishedJob[DetectionJob, ParsedReply]] = (
            queue.SimpleQueue())
        self._pub = self.create_publisher(Detections, "detections", qos.SENSOR_PUB)
        # The worker thread hands results over; the executor publishes them.
        self._wake = self.create_guard_condition(
            guard_callback(self.drops, "detector results", self._publish_results))
        self._scheduler: RequestScheduler[DetectionJob, ParsedReply] = RequestScheduler(
            lambda frame: self._detector.detect(frame.rgb, frame.prompts), self._hand_over,
            min_period)
        p.bind(["min_period"], lambda v: float(v["min_period"]),
               self._scheduler.set_min_period)
        self.create_subscription(Image, "camera/color/image_raw", guard_callback(
            self.drops, "colour image", self._on_image), sensor_qos)
        self.create_subscription(NavigationStatus, "navigation/status", guard_callback(
            self.drops, "navigation status", self._on_status), qos.LATCHED)
        p.seal()
        cfg = self._detector.config
        self.get_logger().info(f"detector: {cfg.backend} backend at {cfg.url}, "
                               f"{len(self._vocabulary)} vocabulary prompts")

    @staticmethod
    def _request_config(server: DetectorConfig, v: Mapping[str, Any]) -> Detector:
        """A detector for ``server`` with the request settings of ``v`` (ValueError for a
        format it does not know)."""
        return Detector(replace(server, **{name: v[name] for name in REQUEST_FIELDS}))

    def _set_vocabulary(self, words: list[str]) -> None:
        self._vocabulary = words
        self._prompts = prompt_list(self._goal, words)

    def _on_status(self, msg: NavigationStatus) -> None:
        goal: list[str] = []
        if msg.state != NavigationStatus.STATE_DONE and msg.goal.strip():
            goal, bad = goal_terms(msg.goal, msg.terms)
            if bad:
                self.drops.drop("bad_goal_term", f"{bad} goal terms of {msg.goal[:80]!r} left "
                                "out (blank, overlong or beyond the limit)")
        if tuple(goal) != self._goal:
            self._goal = tuple(goal)
            self._prompts = prompt_list(goal, self._vocabulary)
            self.get_logger().info(f"goal prompts: {list(goal)}")

    def _on_image(self, msg: Image) -> None:
        try:
            rgb = color_to_rgb(msg)
        except ConversionError as err:
            self.drops.drop("bad_image", str(err))
            return
        if not self._prompts:
            self.drops.drop("no_prompts", "no vocabulary and no active goal: nothing to ask")
            return
        self._scheduler.submit(DetectionJob(msg.header, rgb, self._prompts))

    def _hand_over(self, outcome: FinishedJob[DetectionJob, ParsedReply]) -> None:
        """On the worker thread: queue the outcome and wake the executor."""
        self._results.put(outcome)
        self._wake.trigger()

    def _publish_results(self) -> None:
        while True:
            try:
                outcome = self._results.get_nowait()
            except queue.Empty:
                return
            if isinstance(outcome.error, DetectorReplyError):
                self.drops.drop(outcome.error.reason, outcome.error.detail)
            elif outcome.error is not None:  # a bug in the request path, not the server
                self.drops.exception("detector request", outcome.error)
            elif outcome.result is not None:
                for reason, count in outcome.result.refused.items():
                    for _ in range(count):
                        self.drops.drop(reason, "box left out of a detector reply")
                self._pub.publish(detections_to_msg(list(outcome.result.detections),
                                                    outcome.job.header))

    def destroy_node(self) -> None:
        """Stop the worker first: nothing is handed over once the node goes."""
        self._scheduler.close()
        stats = self._scheduler.stats()
        self.get_logger().info(f"detector: {stats.submitted} frames, {stats.sent} requests, "
                               f"{stats.skipped} frames skipped, {stats.failed} failed")
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run oval_ros detector``."""
    run_node(DetectorNode, args)
