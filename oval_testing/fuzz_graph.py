"""The node graph under fuzz: every node as its own installed process, a stream of malformed
inputs on each interface it consumes, then checks that each node still lives and serves.

Used by ``test/test_fuzz_nodes.py`` (200 inputs per interface, one pass) and
``benchmarks/fuzz_nodes.py`` (any count and seed, crashed nodes restarted and counted).

The graph is the mission's (``sim_bridge`` with a world, ``auto_labeller``, ``mapping``,
``memory``, ``navigation``, reliable sensors, on the simulator's time) plus
``base_controller`` and a second ``sim_bridge`` in ``cmd_vel`` mode under ``/drive`` (the
only ``cmd_vel`` subscriber). Each
runs with ``OVAL_DROP_LOG_PERIOD=0`` (every refused input is logged, so refusals are
counted from the logs) and an address-space limit, so a node that tries to allocate a
hostile amount of memory gets a MemoryError instead of taking the machine down.

Sensor streams are fuzzed a frame at a time: depth, colour, segmentation, camera_info,
camera pose and detections with one stamp, all valid but the stream under test, so a
malformed part reaches the nodes' conversion and integration code, not only the
synchroniser. Services are called one request at a time and every answer is awaited.
"""

from __future__ import annotations

import ctypes
import os
import re
import resource
import signal
import subprocess
import sys
import time
from collections import Counter, deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import OccupancyGrid, Odometry
from oval_interfaces.action import FindObject
from oval_interfaces.msg import (
    Detection,
    Detections,
    FrontierArray,
    MemoryEntryArray,
    NavigationStatus,
    SegmentationClasses,
)
from oval_interfaces.msg import MemoryEntry as MemoryEntryMsg
from oval_interfaces.srv import (
    EvaluateStop,
    ExecuteAction,
    MapFile,
    MemoryStore,
    QueryMemory,
    RejectMemoryEntry,
    RemoveMemoryEntry,
    RequestGoal,
    SimReset,
)
from rcl_interfaces.srv import GetParameters
from rclpy.action import ActionClient
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, RegionOfInterest
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from oval_ros import qos
from oval_ros.geometry import CameraIntrinsics, camera_pose_matrix
from oval_ros.mapping.frontiers import Frontier
from oval_ros.mapping.obstacle_map import OccupancyExport
from oval_ros.mission.graph import executable
from oval_ros.node_kit.common import DROP_LOG_PERIOD_ENV
from oval_ros.robot import DEFAULT_ROBOT
from oval_ros.ros_convert import (
    frontiers_to_msg,
    intrinsics_to_camera_info,
    matrix_to_pose,
    ns_to_stamp,
    numpy_to_image,
    occupancy_to_msg,
    stamp_to_ns,
)
from oval_testing.fuzz import Fuzzer, FuzzLimits, Mutation, apply
from sim_bridge.episodes import (
    GENERATOR_VERSION,
    Dataset,
    WorldRef,
    generate_objectnav_episodes,
    make_lifelong_groups,
)
from sim_bridge.world_generator import generate_world

WORLD_SEED = 0
# The fuzz frames' camera: small (cheap to integrate) but a real pinhole.
FRAME = CameraIntrinsics.from_hfov(64, 48, DEFAULT_ROBOT.sensor.hfov)
CAMERA_FRAME, MAP_FRAME = "camera_color_optical_frame", "map"
# The session of the memory node the fuzz pretends to be (the real one is random).
FUZZ_SESSION = 12345
DROPPED = re.compile(r"dropped input \(([^)]+)\)")
# The navigation's refusal of a map / frontiers / memory publication older than one taken.
STALE_PART = re.compile(r"dropped input \(stale_frame\): (map|frontiers|memory) of frame")
# A node's address space is capped at this (bytes): ~1.5 GB is what one uses when idle.
ADDRESS_SPACE = 4 << 30
PR_SET_PDEATHSIG = 1  # linux/prctl.h
# Streams to the navigation node run while a goal runs (every this many inputs it is
# requested again should it have ended), so inputs reach its planner and frame sync.
GOAL_EVERY = 25
# Service requests in flight at once during a stream.
PIPELINE = 4
# Topic and frame streams wait for their consumers every this many inputs (barrier()).
BARRIER_EVERY = 8
# The graph's nodes by fully qualified name (the cmd_vel simulator under /drive).
NODE_NAMES = {"sim_bridge": "/sim_bridge", "sim_drive": "/drive/sim_bridge",
              "auto_labeller": "/auto_labeller", "mapping": "/mapping", "memory": "/memory",
              "navigation": "/navigation", "base_controller": "/base_controller"}
# A check's service call: tries, and seconds to wait for each answer.
CHECK_TRIES, CHECK_TIMEOUT = 2, 10.0
# The frame check steps the simulator at most this often (0.25 s of sim time each).
FRAME_STEPS = 14
# The navigation check: a goal must make this many steps within GOAL_PROGRESS_S seconds.
GOAL_STEPS, GOAL_PROGRESS_S = 2, 60.0
NAVIGATION_REQUESTS = ("navigation/request_goal", "navigation/cancel",
                       "navigation/find_object")


@dataclass(frozen=True)
class Target:
    """One interface under fuzz: a name (topic, service or action), how it is sent and the
    processes that consume it."""

    name: str
    kind: str  # "frame", "topic", "service" or "action"
    nodes: tuple[str, ...]


TARGETS: tuple[Target, ...] = (
    Target("camera/depth/image_raw", "frame",
           ("mapping", "memory", "auto_labeller", "base_controller")),
    Target("camera/color/image_raw", "frame", ("memory",)),
    Target("camera/segmentation/image_raw", "frame", ("auto_labeller",)),
    Target("camera/camera_info", "frame", ("mapping", "memory", "navigation",
                                           "base_controller")),
    Target("camera/pose", "frame", ("mapping", "memory", "navigation")),
    Target("detections", "frame", ("memory", "navigation")),
    Target("sim/segmentation_classes", "topic", ("auto_labeller",)),
    Target("map", "topic", ("navigation",)),
    Target("frontiers", "topic", ("navigation",)),
    Target("memory/entries", "topic", ("navigation",)),
    Target("memory/changes", "topic", ("navigation",)),
    Target("odom", "topic", ("base_controller",)),
    Target("/drive/cmd_vel", "topic", ("sim_drive",)),
    Target("sim/step", "service", ("sim_bridge",)),
    Target("sim/reset", "service", ("sim_bridge",)),
    Target("evaluation/evaluate_stop", "service", ("sim_bridge",)),
    Target("map/clear", "service", ("mapping",)),
    Target("map/save", "service", ("mapping",)),
    # The loaded map is published to the navigation node too.
    Target("map/load", "service", ("mapping", "navigation")),
    Target("memory/query", "service", ("memory",)),
    Target("memory/remove", "service", ("memory",)),
    Target("memory/reject", "service", ("memory",)),
    Target("memory/save", "service", ("memory",)),
    Target("memory/load", "service", ("memory",)),
    Target("memory/clear", "service", ("memory",)),
    Target("navigation/request_goal", "service", ("navigation",)),
    Target("navigation/cancel", "service", ("navigation",)),
    Target("navigation/find_object", "action", ("navigation",)),
    Target("base_controller/execute", "service", ("base_controller",)),
)
TARGET_BY_NAME = {t.name: t for t in TARGETS}

# Frame streams: topic -> message type, and the graph's nodes that subscribe to each.
FRAME_TOPICS: dict[str, type] = {
    "camera/pose": PoseStamped, "camera/camera_info": CameraInfo,
    "camera/depth/image_raw": Image, "camera/segmentation/image_raw": Image,
    "camera/color/image_raw": Image, "detections": Detections,
}
FRAME_SUBSCRIBERS: dict[str, tuple[str, ...]] = {
    "camera/depth/image_raw": ("mapping", "memory", "auto_labeller", "base_controller"),
    "camera/color/image_raw": ("memory",),
    "camera/segmentation/image_raw": ("auto_labeller",),
    "camera/camera_info": ("mapping", "memory", "navigation", "base_controller"),
    "camera/pose": ("mapping", "memory", "navigation"),
    "detections": ("memory", "navigation"),
}
# Topics the probe subscribes to itself (its checks read them).
PROBE_TOPICS = ("detections", "map", "memory/changes", "sim/segmentation_classes")
TOPIC_TYPES: dict[str, tuple[type, QoSProfile]] = {
    "sim/segmentation_classes": (SegmentationClasses, qos.LATCHED),
    "map": (OccupancyGrid, qos.LATCHED), "frontiers": (FrontierArray, qos.LATCHED),
    "memory/entries": (MemoryEntryArray, qos.LATCHED),
    "memory/changes": (MemoryEntryArray, qos.CHANGES),
    "odom": (Odometry, qos.SENSOR_PUB), "/drive/cmd_vel": (Twist, qos.COMMANDS),
}
SERVICE_TYPES: dict[str, Any] = {
    "sim/step": ExecuteAction, "sim/reset": SimReset, "evaluation/evaluate_stop": EvaluateStop,
    "map/clear": Trigger, "map/save": MapFile, "map/load": MapFile,
    "memory/query": QueryMemory, "memory/remove": RemoveMemoryEntry,
    "memory/reject": RejectMemoryEntry, "memory/save": MemoryStore,
    "memory/load": MemoryStore, "memory/clear": MemoryStore,
    "navigation/request_goal": RequestGoal, "navigation/cancel": Trigger,
    "base_controller/execute": ExecuteAction,
}


@dataclass
class TargetReport:
    """What one interface's stream did."""

    target: str
    tried: int = 0
    answered: int = 0  # services and actions
    refused: int = 0  # answers with success / accepted false
    unanswered: int = 0  # no answer within the timeout from a living node
    crashes: Counter[str] = field(default_factory=Counter)  # node -> deaths
    crash_notes: list[str] = field(default_factory=list)
    drops: dict[str, Counter[str]] = field(default_factory=dict)  # node -> reason -> n
    unhealthy: dict[str, str] = field(default_factory=dict)  # node -> why, after
    families: Counter[str] = field(default_factory=Counter)
    seconds: float = 0.0
    slowest: tuple[float, str] = (0.0, "")  # seconds of the slowest input, and which

    def refusals_logged(self) -> int:
        """Drops the consumer nodes logged during the stream (every reason)."""
        return sum(sum(c.values()) for c in self.drops.values())

    def guarded(self) -> int:
        """Callbacks that raised and were caught by the last-resort guard."""
        return sum(c["callback_error"] for c in self.drops.values())


@dataclass
class NodeProcess:
    """One node process: its command, log and current Popen."""

    name: str
    cmd: list[str]
    log: Path
    proc: subprocess.Popen[bytes] | None = None
    starts: int = 0

    def alive(self) -> bool:
        """Whether the process is running."""
        return self.proc is not None and self.proc.poll() is None

    def log_text(self, start: int = 0) -> str:
        """The log from byte offset ``start``."""
        if not self.log.exists():
            return ""
        with self.log.open("rb") as f:
            f.seek(start)
            return f.read().decode(errors="replace")

    def log_size(self) -> int:
        """Bytes logged so far."""
        return self.log.stat().st_size if self.log.exists() else 0


def _child_setup() -> None:  # runs in the child between fork and exec
    resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE, ADDRESS_SPACE))
    # The node gets SIGTERM when the harness dies (a killed test run, a timeout): in its
    # own session it would otherwise outlive it and keep serving on the domain.
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):  # not Linux: close() is the only way out
        pass


def last_traceback(text: str) -> str:
    """The last 'Traceback ...' block of a log, cut to its last 12 lines."""
    at = text.rfind("Traceback (most recent call last)")
    if at < 0:
        return "\n".join(text.strip().splitlines()[-6:])
    return "\n".join(text[at:].strip().splitlines()[-12:])


def valid_dataset(seed: int = 0) -> dict[str, Any]:
    """A valid episode file's content on world WORLD_SEED (what sim/reset's files mutate)."""
    world = generate_world(WORLD_SEED)
    episodes = generate_objectnav_episodes(world, 2, seed)
    dataset = Dataset(seed, GENERATOR_VERSION, (WorldRef(world.name, WORLD_SEED,
                                                         world.content_hash()),),
                      tuple(make_lifelong_groups(episodes)))
    return dataset.to_dict()


def frame_messages(stamp_ns: int, instance: int = 1) -> dict[str, Any]:
    """A valid frame: every camera stream plus detections, stamped ``stamp_ns``: a wall 2 m
    ahead over the floor, instance ``instance`` in the segmentation, one detection."""
    cam = Header(stamp=ns_to_stamp(stamp_ns), frame_id=CAMERA_FRAME)
    v = np.arange(FRAME.height, dtype=np.float64)[:, None]
    ray_down = (v - FRAME.cy) / FRAME.fy
    floor = np.where(ray_down > 0, DEFAULT_ROBOT.camera.height / np.maximum(ray_down, 1e-9),
                     np.inf)
    depth = np.broadcast_to(np.minimum(floor, 2.0), (FRAME.height, FRAME.width))
    rgb = np.random.default_rng(7).integers(0, 255, (FRAME.height, FRAME.width, 3),
                                            dtype=np.uint8)
    seg = np.full((FRAME.height, FRAME.width), -1, dtype=np.int32)
    seg[16:32, 20:40] = instance
    pose = PoseStamped(header=Header(stamp=cam.stamp, frame_id=MAP_FRAME),
                       pose=matrix_to_pose(camera_pose_matrix(
                           1.0, 1.0, 0.0, DEFAULT_ROBOT.camera.height, 0.0)))
    det = Detections(header=cam, detections=[Detection(
        label="red cup", score=0.8,
        box=RegionOfInterest(x_offset=20, y_offset=16, width=20, height=16))])
    return {
        "camera/pose": pose, "camera/camera_info": intrinsics_to_camera_info(FRAME, cam),
        "camera/depth/image_raw": numpy_to_image(depth.astype(np.float32), "32FC1", cam),
        "camera/segmentation/image_raw": numpy_to_image(seg, "32SC1", cam),
        "camera/color/image_raw": numpy_to_image(rgb, "rgb8", cam), "detections": det,
    }


def topic_message(topic: str, stamp_ns: int) -> Any:
    """A valid message of a fuzzed topic, stamped ``stamp_ns``."""
    header = Header(stamp=ns_to_stamp(stamp_ns), frame_id=MAP_FRAME)
    if topic == "sim/segmentation_classes":
        return SegmentationClasses(header=Header(stamp=header.stamp, frame_id=CAMERA_FRAME),
                                   ids=[1, 2], categories=["cup", "chair"],
                                   color_names=["red", "green"])
    if topic == "map":
        data = np.zeros((40, 40), dtype=np.int8)
        data[:, 30:] = -1
        data[10, :30] = 100
        return occupancy_to_msg(OccupancyExport(data, (-1.0, -1.0), 0.05), header)
    if topic == "frontiers":
        return frontiers_to_msg([Frontier(i, (0.5 * i, 1.0), 20 + i,
                                          np.zeros((0, 2), dtype=np.int64))
                                 for i in range(3)], header)
    if topic in ("memory/entries", "memory/changes"):
        entries = [MemoryEntryMsg(id=i + 1, label=label, labels=[label], label_weights=[1.0],
                                  confidence=0.6, extent=0.3, histogram=[1.0 / 256] * 256,
                                  histogram_bins=[8, 8, 4], crop_count=1, observations=2,
                                  scene_key="default")
                   for i, label in enumerate(("red cup", "chair"))]
        for i, e in enumerate(entries):
            e.position.x, e.position.y, e.position.z = 1.0 + i, 2.0, 0.8
            e.first_seen = e.last_seen = header.stamp
        # A snapshot of a memory node's session, or the change after it.
        full = topic == "memory/entries"
        return MemoryEntryArray(header=header, session=FUZZ_SESSION, revision=1 + (not full),
                                full=full, entries=entries, removed_ids=[] if full else [7])
    if topic == "odom":
        msg = Odometry(header=Header(stamp=header.stamp, frame_id="odom"),
                       child_frame_id="base_link")
        msg.pose.pose.orientation.w = 1.0
        return msg
    if topic == "/drive/cmd_vel":
        return Twist()
    raise KeyError(topic)


def request_message(name: str) -> Any:
    """A valid request of a fuzzed service (or the goal of the action)."""
    if name == "navigation/find_object":
        return FindObject.Goal(goal="cup")
    req = SERVICE_TYPES[name].Request()
    fields = {
        "sim/step": {"action": ExecuteAction.Request.TURN_LEFT},
        "sim/reset": {"world_seed": WORLD_SEED},
        "evaluation/evaluate_stop": {"category": "cup"},
        "map/save": {"path": "fuzz_valid", "overwrite": True},
        "map/load": {"path": "fuzz_valid"},
        "memory/query": {"goal": "cup"}, "memory/remove": {"id": 1},
        "memory/reject": {"id": 1, "goal": "cup"},
        "memory/save": {"scene_key": "default"}, "memory/load": {"scene_key": "default"},
        "memory/clear": {"scene_key": "default"},
        "navigation/request_goal": {"goal": "cup"},
        "base_controller/execute": {"action": ExecuteAction.Request.TURN_LEFT},
    }.get(name, {})
    for key, value in fields.items():
        setattr(req, key, value)
    return req


def sample_of(target: Target, stamp_ns: int) -> Any:
    """The valid sample a target's mutations start from."""
    if target.kind == "frame":
        return frame_messages(stamp_ns)[target.name]
    if target.kind == "topic":
        return topic_message(target.name, stamp_ns)
    return request_message(target.name)


class FuzzGraph:
    """The graph's processes, an rclpy probe on a private context, samples and streams.

    Args:
        work: folder for logs, map files, the memory database and episode files.
        seed: the fuzz seed (each interface's stream is seeded from it and its name).
        env: the environment of every process (ROS_DOMAIN_ID etc. already set).
        restart: restart a node that died during a stream and go on (the benchmark);
            otherwise the stream goes on without it and :meth:`ensure_alive` restarts it.
        timeout: seconds to wait for each service answer.
        deep: the navigation check runs a goal (it must make steps, and the real map,
            frontiers and memory must not be refused as stale); otherwise a goal request
            must be answered accepted or busy.
        goals: streams to the navigation node run while a goal runs.
        params: extra ``name:=value`` parameters per node name.
    """

    def __init__(self, work: Path, seed: int, env: dict[str, str], restart: bool = False,
                 limits: FuzzLimits | None = None, timeout: float = 15.0, deep: bool = True,
                 goals: bool = True, params: dict[str, list[str]] | None = None) -> None:
        self.work = work
        self.seed = seed
        self.restart = restart
        self.timeout = timeout
        self.deep = deep
        self.goals = goals
        self.folders = {"maps": str(work / "maps"), "episodes": str(work / "episodes")}
        for folder in self.folders.values():
            Path(folder).mkdir(parents=True, exist_ok=True)
        (work / "logs").mkdir(parents=True, exist_ok=True)
        self.env = {**env, DROP_LOG_PERIOD_ENV: "0", "ROS_HOME": str(work / "ros_home"),
                    "ROS_LOG_DIR": str(work / "ros_log")}
        self.fuzzer = Fuzzer(seed, limits, valid_dataset(seed))
        # The nodes that take the simulator's frames run on its time (/clock), as a
        # simulated graph should: their clock is what a far-future stamp is measured by.
        stream = ["-p", "reliable_sensors:=true", "-p", "use_sim_time:=true"]
        commands = {
            "sim_bridge": [executable("sim_bridge"), "--ros-args", "-p",
                           f"world_seed:={WORLD_SEED}", "-p", "width:=160", "-p",
                           "height:=120"],
            # Its own time on /drive/clock: /clock is the stepped simulator's.
            "sim_drive": [executable("sim_bridge"), "--ros-args", "-r", "__ns:=/drive",
                          "-r", "/clock:=/drive/clock",
                          "-p", "mode:=cmd_vel", "-p", "width:=32", "-p", "height:=24",
                          "-p", "physics_rate:=20.0", "-p", "odom_rate:=10.0", "-p",
                          "camera_rate:=1.0"],
            "auto_labeller": [executable("auto_labeller"), "--ros-args", *stream],
            "mapping": [executable("mapping"), "--ros-args", *stream, "-p",
                        f"map_dir:={self.folders['maps']}"],
            "memory": [executable("memory"), "--ros-args", *stream, "-p",
                       f"db_path:={work / 'memory.sqlite'}"],
            "navigation": [executable("navigation"), "--ros-args", *stream],
            "base_controller": [executable("base_controller"), "--ros-args"],
        }
        for name, assignments in (params or {}).items():
            for assignment in assignments:
                commands[name] += ["-p", assignment]
        self.nodes = {name: NodeProcess(name, cmd, work / "logs" / f"{name}.log")
                      for name, cmd in commands.items()}
        self._context: Context | None = None
        self._last_ns = 0
        self._clock_ns = 0  # the simulator's newest /clock (its frames' time)
        self.classes: SegmentationClasses | None = None
        self._seen: dict[str, set[int]] = {"detections": set(), "map": set(),
                                           "memory/changes": set()}
        self._drive_odom = 0
        self.status: NavigationStatus | None = None

    # -- processes --------------------------------------------------------------------
    def _spawn(self, node: NodeProcess) -> None:
        with node.log.open("ab") as log:
            log.write(f"\n==== start {node.starts + 1} of {node.name} ====\n".encode())
            log.flush()
            node.proc = subprocess.Popen(node.cmd, stdout=log, stderr=subprocess.STDOUT,
                                         env=self.env, start_new_session=True,
                                         preexec_fn=_child_setup)
        node.starts += 1

    def start(self, ready_timeout: float = 180.0) -> None:
        """Start every process and the probe; wait until all of them are ready and the
        memory's lazily loaded goal layers (WordNet, the text embedding) are loaded."""
        try:
            for node in self.nodes.values():
                self._spawn(node)
            self._start_probe()
            missing = self.wait_ready(list(self.nodes), ready_timeout)
        except BaseException:
            self.close()
            raise
        if missing:
            logs = "\n".join(f"--- {n}\n{self.nodes[n].log_text()[-3000:]}" for n in missing)
            self.close()
            raise RuntimeError(f"nodes not ready after {ready_timeout:.0f} s: {missing}\n"
                               + logs)
        timeout, self.timeout = self.timeout, ready_timeout
        try:  # a word no lexicon knows goes through every layer once
            self._call("memory/query", QueryMemory.Request(goal="quokka"))
        finally:
            self.timeout = timeout

    def _start_probe(self) -> None:
        # Signals stay with the caller (pytest, the benchmark's Ctrl-C).
        self._context = Context()
        rclpy.init(context=self._context, domain_id=int(self.env["ROS_DOMAIN_ID"]),
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(f"fuzz_probe_{os.getpid()}", context=self._context)
        self.executor = SingleThreadedExecutor(context=self._context)
        self.executor.add_node(self.node)
        n = self.node
        n.create_subscription(SegmentationClasses, "sim/segmentation_classes",
                              self._on_classes, qos.LATCHED)
        n.create_subscription(Detections, "detections", lambda m: self._saw("detections", m),
                              qos.SENSOR_SUB_RELIABLE)
        n.create_subscription(OccupancyGrid, "map", lambda m: self._saw("map", m),
                              qos.LATCHED)
        n.create_subscription(MemoryEntryArray, "memory/changes",
                              lambda m: self._saw("memory/changes", m), qos.CHANGES)
        n.create_subscription(Odometry, "/drive/odom", self._on_drive_odom, qos.SENSOR_SUB)
        n.create_subscription(NavigationStatus, "navigation/status", self._on_status,
                              qos.LATCHED)
        n.create_subscription(Clock, "/clock", self._on_clock, qos.CLOCK)
        self.clients = {name: n.create_client(cls, name) for name, cls in
                        SERVICE_TYPES.items()}
        self._parameters = {name: n.create_client(GetParameters, f"{fqn}/get_parameters")
                            for name, fqn in NODE_NAMES.items()}
        self.find_object = ActionClient(n, FindObject, "navigation/find_object")

    def _on_classes(self, msg: SegmentationClasses) -> None:
        # Only the simulator's own table (the fuzz publishes on this topic too).
        if self.classes is None and len(msg.ids) and msg.header.frame_id == CAMERA_FRAME:
            self.classes = msg

    def _saw(self, what: str, msg: Any) -> None:
        self._seen[what].add(stamp_to_ns(msg.header.stamp))

    def _on_drive_odom(self, _: Odometry) -> None:
        self._drive_odom += 1

    def _on_status(self, msg: NavigationStatus) -> None:
        self.status = msg

    def _on_clock(self, msg: Clock) -> None:
        self._clock_ns = max(self._clock_ns, stamp_to_ns(msg.clock))

    def spin(self) -> None:
        """Process the probe's callbacks for up to 20 ms."""
        self.executor.spin_once(timeout_sec=0.02)

    def wait(self, predicate: Callable[[], bool], timeout: float) -> bool:
        """Spin until ``predicate`` holds or ``timeout`` seconds pass."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            self.spin()
        return predicate()

    def _ready(self, name: str) -> bool:
        ready = {
            "sim_bridge": lambda: self.clients["sim/step"].service_is_ready()
            and self.classes is not None,
            "sim_drive": lambda: self._drive_odom > 0,
            "auto_labeller": lambda: ("auto_labeller", "/") in
            self.node.get_node_names_and_namespaces(),
            "mapping": lambda: self.clients["map/clear"].service_is_ready(),
            "memory": lambda: self.clients["memory/query"].service_is_ready(),
            "navigation": lambda: self.clients["navigation/request_goal"].service_is_ready()
            and self.find_object.server_is_ready(),
            "base_controller": lambda: self.clients["base_controller/execute"]
            .service_is_ready(),
        }
        return self.nodes[name].alive() and ready[name]()

    def wait_ready(self, names: list[str], timeout: float) -> list[str]:
        """Wait until the named nodes are ready; returns those that are not."""
        self.wait(lambda: all(self._ready(n) for n in names), timeout)
        return [n for n in names if not self._ready(n)]

    def dead(self) -> list[str]:
        """Nodes whose process has exited."""
        return [n for n, p in self.nodes.items() if not p.alive()]

    def ensure_alive(self, timeout: float = 120.0) -> list[str]:
        """Restart every dead node and wait until it is ready; returns the restarted."""
        restarted = self.dead()
        for name in restarted:
            self._spawn(self.nodes[name])
        missing = self.wait_ready(restarted, timeout)
        if missing:
            raise RuntimeError(f"restarted nodes not ready: {missing}")
        return restarted

    def recover(self, names: list[str], timeout: float = 120.0) -> None:
        """Restart the named nodes (left unhealthy by a stream: a later stream's check must
        not fail for what an earlier one did) and wait until they are ready."""
        for name in names:
            node = self.nodes[name]
            if node.alive() and node.proc is not None:
                node.proc.send_signal(signal.SIGINT)
                try:  # an unhealthy node may be stuck in a long computation: not long
                    node.proc.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    node.proc.kill()
                    node.proc.wait()
        self.ensure_alive(timeout)

    def close(self) -> dict[str, int | None]:
        """Stop the probe and every process (SIGINT, then SIGKILL); their exit codes."""
        if self._context is not None:  # parts may be missing if start-up failed
            if hasattr(self, "find_object"):
                self.find_object.destroy()
            if hasattr(self, "executor"):
                self.executor.shutdown()
            if hasattr(self, "node"):
                self.node.destroy_node()
            self._context.try_shutdown()
            self._context = None
        for node in self.nodes.values():
            if node.alive():
                assert node.proc is not None
                node.proc.send_signal(signal.SIGINT)
        codes: dict[str, int | None] = {}
        for node in self.nodes.values():
            if node.proc is None:
                continue
            try:
                codes[node.name] = node.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                node.proc.kill()
                codes[node.name] = node.proc.wait()
        return codes

    # -- samples ----------------------------------------------------------------------
    def next_stamp(self) -> int:
        """A fresh stamp (ns) in the simulator's time, as a rogue publisher on the graph
        would stamp: just after its newest frame (/clock), strictly increasing. Frames of
        the simulator come every 0.25 s of sim time, so the order of stamps stays true."""
        self._last_ns = max(self._clock_ns + 1000, self._last_ns + 1000)
        return self._last_ns

    def frame(self, stamp_ns: int) -> dict[str, Any]:
        """A valid frame stamped ``stamp_ns`` (see :func:`frame_messages`)."""
        return frame_messages(stamp_ns, int(self.classes.ids[0]) if self.classes else 1)

    def topic_sample(self, topic: str) -> Any:
        """A valid message of a fuzzed topic, stamped now (the simulator's own classes;
        odometry in the system clock, the base controller's)."""
        if topic == "sim/segmentation_classes" and self.classes is not None:
            return self.classes
        return topic_message(topic, time.time_ns() if topic == "odom" else self.next_stamp())

    def request_sample(self, name: str) -> Any:
        """A valid request of a fuzzed service or action."""
        return request_message(name)

    # -- sending ----------------------------------------------------------------------
    def _publishers(self, topics: dict[str, tuple[type, QoSProfile]], expected: dict[str, int]
                    ) -> dict[str, Publisher]:
        pubs = {t: self.node.create_publisher(cls, t, profile)
                for t, (cls, profile) in topics.items()}
        # Matched with every living consumer before the first message (discovery).
        self.wait(lambda: all(pubs[t].get_subscription_count() >= expected[t] for t in pubs),
                  20.0)
        return pubs

    def _destroy(self, pubs: dict[str, Publisher]) -> None:
        # Destroyed after each stream: a restarted node must not get the history of
        # transient-local writers, which holds the last malformed messages.
        for pub in pubs.values():
            self.node.destroy_publisher(pub)

    def _expected(self, topic: str) -> int:
        """Subscribers of ``topic`` among living nodes plus the probe's own."""
        subscribers = FRAME_SUBSCRIBERS.get(topic) or TARGET_BY_NAME[topic].nodes
        return sum(self.nodes[n].alive() for n in subscribers) + (topic in PROBE_TOPICS)

    def _files(self, mutation: Mutation) -> None:
        for ref in mutation.files:
            (Path(self.folders[ref.folder]) / ref.name).write_bytes(ref.content)

    def _call(self, name: str, request: Any, tries: int = 1,
              timeout: float | None = None) -> Any | None:
        """Call a service and await the answer; None when none came within the timeout.

        With ``tries`` > 1 an unanswered request is sent again (checks only): the first
        request to a server that has just started can be lost while DDS still matches its
        reply writer with this client.
        """
        client = self.clients[name]
        timeout = self.timeout if timeout is None else timeout
        for _ in range(tries):
            if not self.wait(client.service_is_ready, timeout):
                return None
            future = client.call_async(request)
            if self.wait(future.done, timeout):
                answer = future.result()
                if name in ("sim/step", "sim/reset") and answer is not None:
                    self._clock_ns = max(self._clock_ns, stamp_to_ns(answer.stamp))
                return answer
            client.remove_pending_request(future)
        return None

    def _check(self, name: str, request: Any) -> Any | None:
        """A check's call: CHECK_TRIES tries of CHECK_TIMEOUT seconds."""
        return self._call(name, request, CHECK_TRIES, CHECK_TIMEOUT)

    def _await(self, future: Future) -> Any | None:
        if not self.wait(future.done, self.timeout):
            return None
        return future.result()

    def run(self, target: Target, count: int) -> TargetReport:
        """Send ``count`` mutations on ``target``; report answers, crashes and drops."""
        report = TargetReport(target.name)
        offsets = {n: self.nodes[n].log_size() for n in target.nodes}
        crashed: set[str] = set()
        t0 = time.monotonic()
        sender = self._sender(target)
        goal = self.goals and "navigation" in target.nodes and (
            target.name not in NAVIGATION_REQUESTS)
        try:
            for mutation in self._mutations(target, count):
                if goal and report.tried % GOAL_EVERY == 0 and self.nodes["navigation"].alive():
                    self._call("navigation/request_goal", RequestGoal.Request(goal="cup"))
                report.tried += 1
                report.families[mutation.family] += 1
                self._files(mutation)
                sent = time.monotonic()
                sender.send(mutation, report)
                if target.kind in ("frame", "topic") and report.tried % BARRIER_EVERY == 0:
                    self.barrier(self._subscribers(target))
                took = time.monotonic() - sent
                if target.kind != "service" and took > report.slowest[0]:
                    report.slowest = (took, f"{mutation.family}: {mutation.detail[:100]}")
                for name in target.nodes:
                    if name not in crashed and not self.nodes[name].alive():
                        self._crashed(name, mutation, report, offsets)
                        if self.restart:
                            sender.close()
                            self.ensure_alive()
                            sender = self._sender(target)
                        else:
                            crashed.add(name)
                if crashed >= set(target.nodes):
                    break  # every consumer is dead: the rest would test nothing
        finally:
            sender.close()
            if goal and self.nodes["navigation"].alive():
                self._call("navigation/cancel", Trigger.Request())
        self._quiet(target.nodes)
        for name in target.nodes:  # deaths while the nodes worked off what was queued
            if name not in crashed and not self.nodes[name].alive():
                self._crashed(name, None, report, offsets)
        for name in target.nodes:
            report.drops[name] = Counter(DROPPED.findall(
                self.nodes[name].log_text(offsets[name])))
        report.seconds = time.monotonic() - t0
        return report

    def _subscribers(self, target: Target) -> set[str]:
        """The graph nodes a topic or frame stream reaches (its consumers and, for a
        frame, every subscriber of the camera streams)."""
        if target.kind == "frame":
            return {n for names in FRAME_SUBSCRIBERS.values() for n in names}
        return set(target.nodes)

    def barrier(self, names: set[str] | list[str], timeout: float = 10.0) -> None:
        """Wait until the living named nodes caught up with what was delivered to them: a
        parameter request goes through the same executor, which takes ready messages
        before ready requests, so its answer comes after the queued messages were
        handled. Paces a stream by its slowest consumer instead of a fixed rate."""
        futures = []
        for name in names:
            client = self._parameters[name]
            if self.nodes[name].alive() and client.service_is_ready():
                futures.append((client, client.call_async(GetParameters.Request())))
        self.wait(lambda: all(f.done() for _, f in futures), timeout)
        for client, future in futures:
            if not future.done():
                client.remove_pending_request(future)

    def _crashed(self, name: str, mutation: Mutation | None, report: TargetReport,
                 offsets: dict[str, int]) -> None:
        report.crashes[name] += 1
        proc = self.nodes[name].proc
        code = proc.returncode if proc is not None else None
        when = (f"after input {report.tried} ({mutation.family}: {mutation.detail[:80]})"
                if mutation is not None else "after the stream, on queued input")
        report.crash_notes.append(f"{name} exited ({code}) {when}:\n"
                                  f"{last_traceback(self.nodes[name].log_text(offsets[name]))}")

    def _quiet(self, names: tuple[str, ...], quiet_s: float = 0.5, limit: float = 15.0) -> None:
        """Wait until the nodes' logs stop growing (they caught up with the stream)."""
        deadline = time.monotonic() + limit
        sizes = {n: self.nodes[n].log_size() for n in names}
        since = time.monotonic()
        while time.monotonic() < deadline:
            self.spin()
            now = {n: self.nodes[n].log_size() for n in names}
            if now != sizes:
                sizes, since = now, time.monotonic()
            elif time.monotonic() - since >= quiet_s:
                return

    def _mutations(self, target: Target, count: int) -> Iterator[Mutation]:
        if target.kind == "frame":
            sample = self.frame(self.next_stamp())[target.name]
        elif target.kind == "topic":
            sample = self.topic_sample(target.name)
        else:
            sample = self.request_sample(target.name)
        stream = self.fuzzer.stream(target.name, sample, frame=target.kind == "frame")
        for _ in range(count):
            yield next(stream)

    def _sender(self, target: Target) -> _Sender:
        if target.kind == "frame":
            return _FrameSender(self, target)
        if target.kind == "topic":
            return _TopicSender(self, target)
        if target.kind == "action":
            return _ActionSender(self, target)
        return _ServiceSender(self, target)

    # -- health -----------------------------------------------------------------------
    def publish_once(self, topic: str, msg: Any) -> None:
        """Publish one message on a fuzzed topic to its consumers (delivered: acked)."""
        cls, profile = TOPIC_TYPES.get(topic) or (type(msg), qos.SENSOR_PUB)
        pubs = self._publishers({topic: (cls, profile)}, {topic: self._expected(topic)})
        pubs[topic].publish(msg)
        pubs[topic].wait_for_all_acked(Duration(seconds=5.0))
        self._destroy(pubs)

    def health(self, names: tuple[str, ...] | list[str], deep: bool | None = None,
               stale_ok: bool = False) -> dict[str, str]:
        """Whether each named node still serves a valid request ('' = yes, else why);
        ``deep`` overrides the graph's choice of navigation check; ``stale_ok``: real
        publications refused as stale during the deep check are no problem (after a
        restart, the restarted node's first ones are older than those applied)."""
        problems: dict[str, str] = {}
        wanted = set(names)
        for name in wanted:
            if not self.nodes[name].alive():
                problems[name] = "process not running"
        living = wanted - set(problems)
        if "memory" in living:
            load = self._check("memory/load", MemoryStore.Request(scene_key="default"))
            if load is None or not load.success:
                problems["memory"] = f"memory/load 'default': {load}"
        if "mapping" in living:
            clear = self._check("map/clear", Trigger.Request())
            if clear is None or not clear.success:
                problems["mapping"] = f"map/clear: {clear}"
        frame_nodes = living & {"sim_bridge", "auto_labeller", "mapping", "memory"}
        if frame_nodes:
            self._frame_health(frame_nodes, problems)
        if "memory" in living and "memory" not in problems:
            query = self._check("memory/query", QueryMemory.Request(goal="cup"))
            if query is None or not query.success:
                problems["memory"] = f"memory/query 'cup': {query}"
        if "navigation" in living:
            self._navigation_health(problems, self.deep if deep is None else deep, stale_ok)
        if "base_controller" in living:
            answer = self._check("base_controller/execute",
                                 ExecuteAction.Request(action=ExecuteAction.Request.TURN_LEFT))
            if answer is None or not answer.message:
                problems["base_controller"] = f"base_controller/execute: {answer}"
        if "sim_drive" in living:
            before = self._drive_odom
            if not self.wait(lambda: self._drive_odom > before + 2, 10.0):
                problems["sim_drive"] = "no /drive/odom for 10 s"
        return {n: problems.get(n, "") for n in names}

    def _frame_health(self, names: set[str], problems: dict[str, str]) -> None:
        """sim/step until a step's frame comes out of the labeller and into map and memory.

        Several steps may be needed: a fuzzed frame stamped up to a few seconds ahead of
        the simulator's time is, by the stamp guard's design, a newer frame than the next
        genuine ones (sim time runs only when stepped); FRAME_STEPS steps are more sim
        time than the guard's max_future + max_backwards (3 s), which bounds that.
        """
        if "sim_bridge" not in self.nodes or not self.nodes["sim_bridge"].alive():
            for n in names:
                problems.setdefault(n, "sim_bridge is down: no frame to check with")
            return
        outputs = {"auto_labeller": "detections", "mapping": "map", "memory": "memory/changes"}
        waiting = {n: outputs[n] for n in names if n in outputs and n not in problems}
        stamps: list[int] = []
        for _ in range(FRAME_STEPS):
            step = self._check("sim/step",
                               ExecuteAction.Request(action=ExecuteAction.Request.TURN_LEFT))
            if step is None or not step.success:
                problems["sim_bridge"] = f"sim/step: {step}"
                for n in waiting:
                    problems.setdefault(n, f"no sim/step frame to check with ({step})")
                return
            stamp = stamp_to_ns(step.stamp)
            stamps.append(stamp)
            topics = list(waiting.values())
            self.wait(partial(self._all_seen, stamp, topics), 10.0)
            waiting = {n: t for n, t in waiting.items() if stamp not in self._seen[t]}
            if not waiting:
                return
        for n, topic in waiting.items():
            problems[n] = (f"none of the frames of {len(stamps)} sim/steps "
                           f"({stamps[0] / 1e9:.2f}..{stamps[-1] / 1e9:.2f} s) reached {topic}")

    def _all_seen(self, stamp: int, topics: list[str]) -> bool:
        return all(stamp in self._seen[t] for t in topics)

    def _navigation_health(self, problems: dict[str, str], deep: bool,
                           stale_ok: bool = False) -> None:
        """A goal is accepted (after cancelling any left running) and makes steps, and the
        real map, frontiers and memory of those steps are not refused as stale (which a
        publication stamped far ahead would make them)."""
        if not deep:
            reply = self._check("navigation/request_goal", RequestGoal.Request(goal="cup"))
            if reply is None or not (reply.accepted or reply.reason.startswith("busy")):
                problems["navigation"] = f"navigation/request_goal 'cup': {reply}"
            self._check("navigation/cancel", Trigger.Request())
            return
        log_start = self.nodes["navigation"].log_size()
        answer: RequestGoal.Response | None = None

        def accepted() -> bool:
            nonlocal answer
            answer = self._check("navigation/request_goal", RequestGoal.Request(goal="cup"))
            if answer is not None and not answer.accepted and answer.reason.startswith("busy"):
                self._call("navigation/cancel", Trigger.Request())
                return False
            return True
        self.wait(accepted, 30.0)
        if answer is None or not answer.accepted:
            problems["navigation"] = f"navigation/request_goal 'cup': {answer}"
            return
        goal_id = answer.goal_id

        def progressed() -> bool:
            s = self.status
            return s is not None and s.goal_id == goal_id and (
                s.steps >= GOAL_STEPS or s.state == NavigationStatus.STATE_DONE)
        moved = self.wait(progressed, GOAL_PROGRESS_S)
        status = self.status
        self._call("navigation/cancel", Trigger.Request())
        if not moved:
            problems["navigation"] = (
                f"goal {goal_id} made fewer than {GOAL_STEPS} steps in {GOAL_PROGRESS_S:.0f} "
                f"s (last status: {status.state_name if status else None}, "
                f"{status.steps if status else 0} steps, {status.message if status else ''!r})")
        elif status is not None and status.state == NavigationStatus.STATE_DONE and (
                status.steps < GOAL_STEPS):
            problems["navigation"] = (f"goal {goal_id} ended after {status.steps} steps: "
                                      f"{status.outcome} ({status.message})")
        elif not stale_ok:
            stale = STALE_PART.findall(self.nodes["navigation"].log_text(log_start))
            if stale:
                problems["navigation"] = (f"{len(stale)} publications of the real "
                                          f"{sorted(set(stale))} refused as stale during "
                                          "the goal")


class _Sender:
    """Sends one target's mutations (subclasses per kind)."""

    def __init__(self, graph: FuzzGraph, target: Target) -> None:
        self.graph = graph
        self.target = target

    def send(self, mutation: Mutation, report: TargetReport) -> None:
        """Send one mutated input (and await its answer, for services)."""
        raise NotImplementedError

    def close(self) -> None:
        """Release what the sender created."""


class _FrameSender(_Sender):
    def __init__(self, graph: FuzzGraph, target: Target) -> None:
        super().__init__(graph, target)
        topics = {t: (cls, qos.SENSOR_PUB) for t, cls in FRAME_TOPICS.items()}
        self.pubs = graph._publishers(topics, {t: graph._expected(t) for t in topics})

    def send(self, mutation: Mutation, report: TargetReport) -> None:
        g = self.graph
        msgs = g.frame(g.next_stamp())
        if mutation.scope == "frame":
            msgs = {t: apply(m, mutation, g.folders) for t, m in msgs.items()}
        else:
            msgs[self.target.name] = apply(msgs[self.target.name], mutation, g.folders)
        for topic, msg in msgs.items():
            self.pubs[topic].publish(msg)
        for pub in self.pubs.values():
            pub.wait_for_all_acked(Duration(seconds=2.0))
        g.executor.spin_once(timeout_sec=0.0)

    def close(self) -> None:
        # The last frame is a valid one, as a camera's next frame would be: what was wrong
        # with the last fuzzed one must not outlive the stream only because the stepped
        # simulator sends no frame until stepped.
        g = self.graph
        for topic, msg in g.frame(g.next_stamp()).items():
            self.pubs[topic].publish(msg)
        for pub in self.pubs.values():
            pub.wait_for_all_acked(Duration(seconds=2.0))
        g._destroy(self.pubs)


class _TopicSender(_Sender):
    def __init__(self, graph: FuzzGraph, target: Target) -> None:
        super().__init__(graph, target)
        self.pubs = graph._publishers({target.name: TOPIC_TYPES[target.name]},
                                      {target.name: graph._expected(target.name)})

    def send(self, mutation: Mutation, report: TargetReport) -> None:
        g = self.graph
        pub = self.pubs[self.target.name]
        pub.publish(apply(g.topic_sample(self.target.name), mutation, g.folders))
        pub.wait_for_all_acked(Duration(seconds=2.0))
        g.executor.spin_once(timeout_sec=0.0)

    def close(self) -> None:
        # The last word on a latched topic is a valid message (the classes the labeller
        # needs; a map, frontiers and memory the real nodes' next ones replace).
        pub = self.pubs[self.target.name]
        pub.publish(self.graph.topic_sample(self.target.name))
        pub.wait_for_all_acked(Duration(seconds=2.0))
        self.graph._destroy(self.pubs)


class _ServiceSender(_Sender):
    """Keeps up to PIPELINE requests in flight (the node answers them back to back, so the
    stream is not paced by round trips); goal requests one at a time (each accepted goal
    is cancelled before the next request)."""

    def __init__(self, graph: FuzzGraph, target: Target) -> None:
        super().__init__(graph, target)
        self.depth = 1 if target.name in NAVIGATION_REQUESTS else PIPELINE
        self.pending: deque[tuple[Future, float, str]] = deque()
        self.report: TargetReport | None = None

    def send(self, mutation: Mutation, report: TargetReport) -> None:
        g = self.graph
        self.report = report
        client = g.clients[self.target.name]
        if not g.wait(client.service_is_ready, g.timeout):
            report.unanswered += all(g.nodes[n].alive() for n in self.target.nodes)
            return
        request = apply(g.request_sample(self.target.name), mutation, g.folders)
        self.pending.append((client.call_async(request), time.monotonic(),
                             f"{mutation.family}: {mutation.detail[:100]}"))
        while len(self.pending) >= self.depth:
            self._settle()

    def _settle(self) -> None:
        """Await the oldest request in flight and account for its answer."""
        g, report = self.graph, self.report
        assert report is not None
        future, sent, what = self.pending.popleft()
        if not g.wait(future.done, max(0.0, g.timeout - (time.monotonic() - sent))):
            g.clients[self.target.name].remove_pending_request(future)
            report.unanswered += all(g.nodes[n].alive() for n in self.target.nodes)
            return
        took = time.monotonic() - sent
        if took > report.slowest[0]:
            report.slowest = (took, what)
        answer = future.result()
        report.answered += 1
        report.refused += not getattr(answer, "success", getattr(answer, "accepted", True))
        if self.target.name in ("sim/step", "sim/reset"):
            g._clock_ns = max(g._clock_ns, stamp_to_ns(answer.stamp))
        if self.target.name == "navigation/request_goal" and answer.accepted:
            g._call("navigation/cancel", Trigger.Request())  # free it for the next one

    def close(self) -> None:
        while self.pending:
            self._settle()
        if self.target.name.startswith("memory/"):
            # Fuzzed loads switch scenes; the checks and later streams use 'default'.
            self.graph._call("memory/load", MemoryStore.Request(scene_key="default"))


class _ActionSender(_Sender):
    def send(self, mutation: Mutation, report: TargetReport) -> None:
        g = self.graph
        goal = apply(g.request_sample(self.target.name), mutation, g.folders)
        if not g.wait(g.find_object.server_is_ready, g.timeout):
            report.unanswered += 1
            return
        handle = g._await(g.find_object.send_goal_async(goal))
        if handle is None:
            report.unanswered += all(g.nodes[n].alive() for n in self.target.nodes)
            return
        report.answered += 1
        report.refused += not handle.accepted
        if handle.accepted:
            g._await(handle.cancel_goal_async())


def default_env(domain_id: int) -> dict[str, str]:
    """The processes' environment: this one with localhost discovery and ``domain_id``."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    return env
