"""The mission's ROS side: drive the graph through its services, watch its topics.

The mission is the evaluator: besides the robot's own interfaces it calls the simulator's
evaluation-only service (``evaluation/evaluate_stop``) for success and SPL inputs.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid
from numpy.typing import NDArray
from oval_interfaces.msg import FrontierArray, MemoryEntryArray, NavigationStatus
from oval_interfaces.srv import EvaluateStop, MemoryStore, RequestGoal, SimReset
from rclpy.context import Context
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import Image
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from oval_ros import qos
from oval_ros.benchmark.memory_quality import seen_pixels
from oval_ros.mapping.obstacle_map import OccupancyExport
from oval_ros.memory.feed import MemoryFeed
from oval_ros.node_kit.common import default_executor
from oval_ros.ros_convert import (
    ConversionError,
    image_to_numpy,
    msg_to_occupancy,
    msg_to_update,
    stamp_to_ns,
)
from sim_bridge.ground_truth import spl

# Simulator instance ids are small; a larger one is a corrupt frame, not a count to size.
MAX_INSTANCE_ID = 1_000_000
# Idempotent requests (clear, reset, evaluate) unanswered this long are sent again (s):
# longer than a loaded machine takes to reset a world, shorter than a DDS lease.
IDEMPOTENT_RETRY_S = 10.0


class MissionError(RuntimeError):
    """The graph did not answer as it must (the text says what and where to look)."""


@dataclass
class GoalRecord:
    """One goal as the evaluator saw it."""

    index: int
    goal: str
    category: str | None
    goal_id: str = ""
    outcome: str = ""
    message: str = ""
    steps: int = 0
    travelled: float = 0.0
    shortest: float = math.inf
    success: bool = False
    spl: float = 0.0
    memory_used: bool = False
    candidates_tried: int = 0
    frontiers_tried: int = 0
    seconds: float = 0.0
    trajectory: list[tuple[float, float]] = field(default_factory=list)
    target: tuple[float, float] | None = None
    occupancy: OccupancyExport | None = None
    frontiers: list[tuple[float, float]] = field(default_factory=list)
    entries: list[dict[str, Any]] = field(default_factory=list)
    # Evaluator: the memory's quality at the goal's end (oval_ros.benchmark.memory_quality).
    memory_quality: dict[str, float | int] = field(default_factory=dict)


class MissionClient:
    """An rclpy node on a private context, spun by the mission itself."""

    def __init__(self, rehearsal: bool = False) -> None:
        """``rehearsal``: the graph of :func:`oval_ros.mission.graphs.rehearsal_graph`, whose
        simulator keeps its ground truth under ``evaluation/`` and whose streams have other
        readers."""
        self.stream_readers = self.REHEARSAL_READERS if rehearsal else self.STREAM_READERS
        self.context = Context()
        # Ctrl-C stays Python's KeyboardInterrupt, which the mission turns into a clean stop:
        # rclpy's own handler lost a SIGINT that arrived while this client was starting.
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("oval_mission", context=self.context)
        self.executor = default_executor(self.context)
        self.executor.add_node(self.node)
        n = self.node
        self.status: list[NavigationStatus] = []
        self.maps: list[OccupancyGrid] = []
        self.frontiers: list[FrontierArray] = []
        self.memory = MemoryFeed()  # the memory as of its newest frame
        self.poses: list[PoseStamped] = []
        self.markers: list[MarkerArray] = []
        n.create_subscription(NavigationStatus, "navigation/status", self.status.append,
                              qos.LATCHED)
        n.create_subscription(OccupancyGrid, "map", self._keep_last(self.maps), qos.LATCHED)
        n.create_subscription(FrontierArray, "frontiers", self._keep_last(self.frontiers),
                              qos.LATCHED)
        for topic, profile in (("memory/entries", qos.LATCHED),
                               ("memory/changes", qos.CHANGES)):
            n.create_subscription(MemoryEntryArray, topic, self._on_memory, profile)
        n.create_subscription(MarkerArray, "navigation/markers", self._keep_last(self.markers),
                              qos.LATCHED)
        n.create_subscription(PoseStamped, "pose", self.poses.append, qos.SENSOR_SUB_RELIABLE)
        # Evaluator: how much of each instance the camera showed (seen objects).
        self.max_pixels: NDArray[np.int64] = np.zeros(0, np.int64)
        self.frame_pixels = 0
        segmentation = ("evaluation/segmentation/image_raw" if rehearsal
                        else "camera/segmentation/image_raw")
        n.create_subscription(Image, segmentation, self._on_segmentation,
                              qos.SENSOR_SUB_RELIABLE)
        self.reset = n.create_client(SimReset, "sim/reset")
        self.evaluate = n.create_client(EvaluateStop, "evaluation/evaluate_stop")
        self.request = n.create_client(RequestGoal, "navigation/request_goal")
        self.cancel = n.create_client(Trigger, "navigation/cancel")
        self.clear_map = n.create_client(Trigger, "map/clear")
        self.clear_memory = n.create_client(MemoryStore, "memory/clear")

    def _on_memory(self, msg: MemoryEntryArray) -> None:
        self.memory.offer(msg_to_update(msg)[0])

    def _on_segmentation(self, msg: Image) -> None:
        try:
            seg = image_to_numpy(msg, ("32SC1",))
        except ConversionError:
            return
        if seg.size and int(seg.max()) > MAX_INSTANCE_ID:  # counts are indexed by id
            return
        self.max_pixels = seen_pixels(self.max_pixels, seg.astype(np.int32, copy=False))
        self.frame_pixels = int(seg.shape[0] * seg.shape[1])

    @staticmethod
    def _keep_last(box: list[Any]) -> Callable[[Any], None]:
        def keep(msg: Any) -> None:
            box[:] = [msg]
        return keep

    def close(self) -> None:
        """Destroy the node and shut the private context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()

    def wait(self, predicate: Callable[[], bool], timeout: float, what: str) -> None:
        """Spin until ``predicate`` holds; MissionError naming ``what`` after ``timeout``."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                raise MissionError(f"timed out after {timeout:.0f} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.05)

    def call(self, client: Any, request: Any, timeout: float = 60.0,
             retry: float | None = None) -> Any:
        """Call a service and return its response. With ``retry`` (s), an idempotent
        request unanswered that long is withdrawn and sent again, until ``timeout``: a
        request to a server that was killed and restarted is lost while DDS still lists
        the dead one."""
        self.wait(client.service_is_ready, timeout, f"service {client.srv_name}")
        deadline = time.monotonic() + timeout
        while True:
            future = client.call_async(request)
            attempt = deadline - time.monotonic()
            if retry is not None:
                attempt = min(attempt, retry)
            try:
                self.wait(future.done, max(attempt, 0.0), f"an answer from {client.srv_name}")
                return future.result()
            except MissionError:
                client.remove_pending_request(future)
                if time.monotonic() >= deadline:
                    raise MissionError(f"timed out after {timeout:.0f} s waiting for an "
                                       f"answer from {client.srv_name}") from None
                self.node.get_logger().warn(f"no answer from {client.srv_name} in "
                                            f"{retry:g} s; asking again")

    # Subscribers each stream must have before the first frame, or that frame is lost to
    # a node whose subscription is not matched yet (the streams are volatile).
    STREAM_READERS: ClassVar[dict[str, int]] = {
        "camera/depth/image_raw": 3,  # auto_labeller, mapping, memory
        "camera/segmentation/image_raw": 1,  # auto_labeller
        "camera/color/image_raw": 1,  # memory
        "camera/camera_info": 3,  # mapping, memory, navigation
        "camera/pose": 3,  # mapping, memory, navigation
        "detections": 2,  # memory, navigation
    }
    REHEARSAL_READERS: ClassVar[dict[str, int]] = {
        "camera/depth/image_raw": 4,  # mapping, memory, base_controller, the model server
        "camera/color/image_raw": 3,  # memory, detector, the model server
        "camera/camera_info": 4,  # mapping, memory, navigation, camera_pose
        "odom": 2,  # base_controller, camera_pose
        "camera/pose": 3,  # mapping, memory, navigation
        "detections": 2,  # memory, navigation
    }

    def wait_ready(self, timeout: float) -> None:
        """Every service the mission uses is up and every stream has all its readers."""
        for client in (self.reset, self.evaluate, self.request, self.clear_map,
                       self.clear_memory):
            self.wait(client.service_is_ready, timeout, f"service {client.srv_name}")
        for topic, readers in self.stream_readers.items():
            self.wait(self._has_readers(topic, readers), timeout,
                      f"{readers} subscribers of {topic}")

    def _has_readers(self, topic: str, readers: int) -> Callable[[], bool]:
        return lambda: self.node.count_subscribers(topic) >= readers

    def wait_frame(self, stamp_ns: int, timeout: float) -> None:
        """Map, frontiers and memory have integrated the frame of ``stamp_ns``."""
        def caught_up() -> bool:
            return self.memory.stamp >= stamp_ns and all(
                box and stamp_to_ns(box[-1].header.stamp) >= stamp_ns
                for box in (self.maps, self.frontiers))
        self.wait(caught_up, timeout, "map, frontiers and memory of the start frame")

    def start_group(self, world_seed: int, floor: int, timeout: float) -> None:
        """A new episode group: empty map and memory, world loaded, robot at its start."""
        for client, request in ((self.clear_map, Trigger.Request()),
                                (self.clear_memory, MemoryStore.Request())):
            answer = self.call(client, request, timeout, IDEMPOTENT_RETRY_S)
            if not answer.success:
                raise MissionError(f"{client.srv_name}: {answer.message}")
        self._reset(SimReset.Request(world_seed=world_seed, floor=floor), timeout)
        self.max_pixels = np.zeros(0, np.int64)

    def continue_group(self, timeout: float) -> None:
        """The next goal of the group starts where the last ended (the paper's protocol);
        the reset keeps the robot's exact pose and only restarts the path length."""
        self._reset(SimReset.Request(keep_pose=True), timeout)

    def _reset(self, request: SimReset.Request, timeout: float) -> None:
        answer = self.call(self.reset, request, timeout, IDEMPOTENT_RETRY_S)
        if not answer.success:
            raise MissionError(f"sim/reset: {answer.message}")
        self.poses.clear()
        self.wait_frame(stamp_to_ns(answer.stamp), timeout)

    def run_goal(self, record: GoalRecord, group: str, timeout: float) -> GoalRecord:
        """Request one goal, wait for its end on the status topic, evaluate the STOP."""
        start = time.monotonic()
        if record.category is not None:
            before = self.call(self.evaluate, EvaluateStop.Request(category=record.category),
                               retry=IDEMPOTENT_RETRY_S)
            record.shortest = before.geodesic_distance if before.success else math.inf
        answer = self.call(self.request, RequestGoal.Request(goal=record.goal, group=group))
        if not answer.accepted:
            raise MissionError(f"goal {record.goal!r} refused: {answer.reason}")
        record.goal_id = answer.goal_id

        def done() -> bool:
            last = self.status[-1] if self.status else None
            return bool(last and last.goal_id == answer.goal_id
                        and last.state == NavigationStatus.STATE_DONE)
        try:
            self.wait(done, timeout, f"goal {record.goal!r} to finish")
        except MissionError:
            self.call(self.cancel, Trigger.Request())
            raise
        final = self.status[-1]
        record.seconds = time.monotonic() - start
        record.outcome, record.message = final.outcome, final.message
        record.steps, record.memory_used = int(final.steps), bool(final.memory_used)
        record.candidates_tried = int(final.candidates_tried)
        record.frontiers_tried = int(final.frontiers_tried)
        # The last frame's pose, map and memory (all published before the status).
        self.executor.spin_once(timeout_sec=0.2)
        record.trajectory = [(m.pose.position.x, m.pose.position.y) for m in self.poses]
        if record.category is not None:
            after = self.call(self.evaluate, EvaluateStop.Request(category=record.category),
                              retry=IDEMPOTENT_RETRY_S)
            record.travelled = after.path_length
            record.success = final.outcome == "stopped" and after.within_success_distance
            record.spl = (spl(record.success, record.shortest, record.travelled)
                          if math.isfinite(record.shortest) else 0.0)
        self._snapshot(record)
        return record

    def _snapshot(self, record: GoalRecord) -> None:
        if self.maps:
            record.occupancy = msg_to_occupancy(self.maps[-1])
        if self.frontiers:
            record.frontiers = [(f.position.x, f.position.y)
                                for f in self.frontiers[-1].frontiers]
        if self.memory.synced:
            record.entries = [
                {"id": int(e.id), "label": e.label, "confidence": float(e.confidence),
                 "position": [float(v) for v in e.position], "labels": dict(e.labels),
                 "extent": float(e.extent), "rejections": int(e.rejections),
                 "observations": int(e.observations), "scene_key": e.scene_key}
                for e in (self.memory.entries[i] for i in sorted(self.memory.entries))
            ]
        for array in self.markers:
            for m in array.markers:
                if m.ns == "target" and m.action == m.ADD:
                    record.target = (m.pose.position.x, m.pose.position.y)

