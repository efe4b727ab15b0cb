"""SIGINT storm: every node executable interrupted at random moments, from its first
imports to the middle of its callbacks; each interruption must end in exit 0 with no
traceback, and the base controller's last Twist must be zero.

Used by ``test/test_sigint_storm.py`` (a few rounds) and ``benchmarks/sigint_storm.py``
(100 per node). A round starts the six node executables at once, each in its own namespace
with its inputs flowing from a feeder on a private rclpy context: camera frames and
detections for the labeller, mapping, memory and navigation, ``sim/step`` calls back to
back for the simulator, and for the base controller a fake base (odometry, depth) and
actions back to back, its ``cmd_vel`` recorded. Each node gets SIGINT at its own seeded
moment, uniform in a window after its start; a node that has not exited 15 s later is
killed and counted as hung.
"""

from __future__ import annotations

import itertools
import os
import random
import signal
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import rclpy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from oval_interfaces.srv import ExecuteAction
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from oval_ros import qos
from oval_ros.base import render_depth
from oval_ros.geometry import base_pose_matrix
from oval_ros.mission.graph import executable
from oval_ros.robot import DEFAULT_ROBOT
from oval_ros.ros_convert import intrinsics_to_camera_info, matrix_to_pose, numpy_to_image
from oval_testing.fuzz_graph import frame_messages

NODES = ("sim_bridge", "auto_labeller", "mapping", "memory", "navigation", "base_controller")
# Seconds a node may take from SIGINT to exit before it counts as hung (the teardown
# watchdog of run_node ends any teardown within 7 s).
EXIT_LIMIT_S = 15.0
FRAME_PERIOD_S = 0.1  # camera frames and the fake base's depth
ODOM_PERIOD_S = 0.02
# Every action the fake base is asked for turns or drives it, so a stop lands mid-motion.
ACTIONS = (ExecuteAction.Request.TURN_LEFT, ExecuteAction.Request.MOVE_FORWARD,
           ExecuteAction.Request.TURN_RIGHT)


@dataclass
class Interruption:
    """One interrupted run of one node."""

    node: str
    delay: float  # seconds from start to SIGINT
    code: int | None  # exit code; None = hung (killed)
    traceback: bool  # "Traceback" in its output
    last_twist: tuple[float, float] | None = None  # base_controller: last cmd_vel seen
    twists: int = 0  # base_controller: cmd_vel messages seen
    log: Path | None = None  # its output

    @property
    def clean(self) -> bool:
        """Exit 0, no traceback and, for the base controller, a zero last Twist."""
        return (self.code == 0 and not self.traceback
                and self.last_twist in (None, (0.0, 0.0)))


@dataclass
class StormReport:
    """Every run of a storm."""

    outcomes: list[Interruption] = field(default_factory=list)

    def by_node(self) -> dict[str, list[Interruption]]:
        """The runs grouped by node, in NODES order."""
        return {n: [o for o in self.outcomes if o.node == n] for n in NODES}

    def failures(self) -> list[Interruption]:
        """Runs that did not end cleanly."""
        return [o for o in self.outcomes if not o.clean]

    def table(self) -> str:
        """One line per node: runs, exit 0, other exits, hung, tracebacks, zero last Twist."""
        lines = [f"{'node':16s} {'runs':>5s} {'exit0':>6s} {'other':>6s} {'hung':>5s} "
                 f"{'trace':>6s} {'zero_twist':>10s}"]
        for node, runs in self.by_node().items():
            zero = sum(o.last_twist == (0.0, 0.0) for o in runs)
            moved = sum(o.twists > 0 for o in runs)
            lines.append(
                f"{node:16s} {len(runs):5d} {sum(o.code == 0 for o in runs):6d} "
                f"{sum(o.code not in (0, None) for o in runs):6d} "
                f"{sum(o.code is None for o in runs):5d} "
                f"{sum(o.traceback for o in runs):6d} "
                f"{f'{zero}/{moved}' if node == 'base_controller' else '-':>10s}")
        return "\n".join(lines)


class _Run:
    """One node process of a round, with the feeder's endpoints for it."""

    def __init__(self, feeder: Node, command: str, node: str, ns: str, delay: float,
                 log: Path, extra: list[str]) -> None:
        self.node, self.ns, self.delay, self.log = node, ns, delay, log
        self.twists: list[tuple[float, float]] = []
        self.interrupted_at: float | None = None
        self.hung = False
        self._feeder = feeder
        self._subscription: Any = None
        self._client: Any = None
        self._pending: Any = None
        if node == "base_controller":
            self._subscription = feeder.create_subscription(
                Twist, f"{ns}/cmd_vel", self._on_cmd, qos.COMMANDS)
            self._client = feeder.create_client(ExecuteAction, f"{ns}/base_controller/execute")
        elif node == "sim_bridge":
            self._client = feeder.create_client(ExecuteAction, f"{ns}/sim/step")
        with log.open("wb") as sink:
            self.proc = subprocess.Popen(
                [command, "--ros-args", "-r", f"__ns:={ns}", *extra],
                stdout=sink, stderr=subprocess.STDOUT, env=os.environ.copy())
        self.started = time.monotonic()

    def _on_cmd(self, msg: Twist) -> None:
        self.twists.append((msg.linear.x, msg.angular.z))

    def request(self, rng: random.Random) -> None:
        """Keep one service call in flight (sim/step or the base controller's execute)."""
        if self._client is None or not self.alive():
            return
        if self._pending is not None and not self._pending.done():
            return
        if self._client.service_is_ready():
            self._pending = self._client.call_async(
                ExecuteAction.Request(action=rng.choice(ACTIONS)))

    def alive(self) -> bool:
        """Whether the process still runs."""
        return self.proc.poll() is None

    def close(self) -> None:
        """Drop the feeder's endpoints for this run."""
        if self._client is not None:
            self._feeder.destroy_client(self._client)
        if self._subscription is not None:
            self._feeder.destroy_subscription(self._subscription)


class _Feeder:
    """The storm's own rclpy node: camera frames for every run's namespace, a fake base's
    odometry and depth for the base controller's."""

    def __init__(self) -> None:
        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(f"sigint_storm_{os.getpid()}", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._pubs: dict[tuple[str, str], Any] = {}
        camera = DEFAULT_ROBOT.camera
        self._intrinsics = DEFAULT_ROBOT.sensor.intrinsics()
        # An open floor ahead: the corridor stays clear, so forward moves run.
        self._depth = render_depth(self._intrinsics, camera.height, camera.tilt, [],
                                   camera_x=camera.x, max_range=DEFAULT_ROBOT.sensor.depth_max)
        self._frames_at = 0.0
        self._odom_at = 0.0

    def _publisher(self, ns: str, topic: str, kind: Any) -> Any:
        key = (ns, topic)
        if key not in self._pubs:
            self._pubs[key] = self.node.create_publisher(kind, f"{ns}/{topic}", qos.SENSOR_PUB)
        return self._pubs[key]

    def _header(self, frame: str) -> Header:
        return Header(stamp=self.node.get_clock().now().to_msg(), frame_id=frame)

    def feed(self, runs: list[_Run]) -> None:
        """Publish whatever is due to every live run."""
        now = time.monotonic()
        frames = now - self._frames_at >= FRAME_PERIOD_S
        odom = now - self._odom_at >= ODOM_PERIOD_S
        if frames:
            self._frames_at = now
        if odom:
            self._odom_at = now
        for run in runs:
            if not run.alive() or run.node == "sim_bridge":
                continue
            if run.node == "base_controller":
                if odom:
                    msg = Odometry(header=self._header("odom"), child_frame_id="base_link")
                    msg.pose.pose = matrix_to_pose(base_pose_matrix(0.0, 0.0, 0.0))
                    self._publisher(run.ns, "odom", Odometry).publish(msg)
                if frames:
                    header = self._header("camera_depth_optical_frame")
                    self._publisher(run.ns, "camera/camera_info", CameraInfo).publish(
                        intrinsics_to_camera_info(self._intrinsics, header))
                    self._publisher(run.ns, "camera/depth/image_raw", Image).publish(
                        numpy_to_image(self._depth, "32FC1", header))
            elif frames:
                stamp = self.node.get_clock().now().nanoseconds
                for topic, msg in frame_messages(stamp).items():
                    self._publisher(run.ns, topic, type(msg)).publish(msg)

    def spin_once(self) -> None:
        """Process callbacks for up to 10 ms."""
        self.executor.spin_once(timeout_sec=0.01)

    def drop(self, ns: str) -> None:
        """Destroy the publishers of one namespace."""
        for key in [k for k in self._pubs if k[0] == ns]:
            self.node.destroy_publisher(self._pubs.pop(key))

    def close(self) -> None:
        """Destroy the node and shut the private context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def run_storm(rounds: int, seed: int, window: tuple[float, float], log_dir: Path,
              nodes: tuple[str, ...] = NODES, bin_dir: Path | None = None,
              progress: Callable[[int, StormReport], None] | None = None) -> StormReport:
    """``rounds`` rounds of every node in ``nodes``, each SIGINTed once per round at a
    seeded moment uniform in ``window`` (seconds after its start). The executables are the
    installed ones, or those in ``bin_dir`` (another build to compare with)."""
    rng = random.Random(seed)
    report = StormReport()
    feeder = _Feeder()
    namespaces = itertools.count()
    log_dir.mkdir(parents=True, exist_ok=True)
    try:
        for r in range(rounds):
            runs = []
            for node in nodes:
                ns = f"/storm{os.getpid()}_{next(namespaces)}"
                extra = (["-p", f"db_path:={log_dir / f'memory_{r}.sqlite'}"]
                         if node == "memory" else [])
                command = executable(node) if bin_dir is None else str(bin_dir / node)
                runs.append(_Run(feeder.node, command, node, ns, rng.uniform(*window),
                                 log_dir / f"{node}_{r}.log", extra))
            _drive_round(feeder, runs, rng)
            for run in runs:
                text = run.log.read_text(errors="replace")
                report.outcomes.append(Interruption(
                    run.node, run.delay, None if run.hung else run.proc.returncode,
                    "Traceback" in text,
                    run.twists[-1] if run.twists else None, len(run.twists), run.log))
                run.close()
                feeder.drop(run.ns)
            if progress is not None:
                progress(r, report)
    finally:
        feeder.close()
    return report


def _drive_round(feeder: _Feeder, runs: list[_Run], rng: random.Random) -> None:
    """Feed every run, SIGINT each at its moment, wait for each to exit (kill a hung one)."""
    while True:
        now = time.monotonic()
        for run in runs:
            if run.interrupted_at is None and now - run.started >= run.delay:
                if run.alive():
                    run.proc.send_signal(signal.SIGINT)
                run.interrupted_at = now
            elif run.interrupted_at is not None and run.alive() and \
                    now - run.interrupted_at > EXIT_LIMIT_S:
                run.hung = True
                run.proc.kill()
                run.proc.wait()
            run.request(rng)
        if all(run.interrupted_at is not None and not run.alive() for run in runs):
            break
        feeder.feed(runs)
        feeder.spin_once()
    # cmd_vel sent just before the exit may still be in flight to the feeder.
    deadline = time.monotonic() + 0.3
    while time.monotonic() < deadline:
        feeder.spin_once()
