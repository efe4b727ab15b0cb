"""Discrete actions on a velocity-driven base: accuracy and time per action.

cmd_vel mode: ``sim_bridge`` (mode:=cmd_vel) and ``base_controller`` run as processes; this
script's rclpy probe calls ``base_controller/execute`` directly and reads the ground truth
from sim_bridge's ``pose`` topic (the base pose in ``map`` of every camera frame; the
controller's answer names the frame taken after the base came to rest, so the pose of
that stamp is where the action ended). For each profile of speed and acceleration limits,
the figures are the achieved turn error (deg) against the nominal 30 deg, the forward error
(m) against the nominal 0.25 m (along the start heading; the sideways drift besides), and
the wall-clock time per action (call to answer). The controller closes its loop on
``odom``, exact unless ``--odom-noise`` makes sim_bridge's odometry drift; the errors are
then the controller's plus the odometry's.

Stepped mode, in the same run afterwards: ``sim_bridge`` in its default mode, the same
actions through ``sim/step``, the time per call and the same errors (exact by design).

The robot starts in open space: the free cell with at least ``CLEARANCE`` m to every wall
and object (simulator ground truth, which only a benchmark may read) nearest the world's
seeded start. One cycle is MOVE_FORWARD, 6 x TURN_LEFT, MOVE_FORWARD, 6 x TURN_RIGHT, so
the robot shuttles between two points 0.25 m apart and never leaves that space.

Run: source scripts/env.sh && python benchmarks/bench_base.py [--cycles 4] [--seed 4]
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped
from oval_interfaces.srv import ExecuteAction, SimReset
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from oval_ros import qos
from oval_ros.actions import FORWARD_STEP_M, TURN_ANGLE_RAD, Action
from oval_ros.geometry import wrap_angle, yaw_of
from oval_ros.mission.graph import executable, ros_environment
from oval_ros.ros_convert import pose_to_matrix, stamp_to_ns
from sim_bridge.ground_truth import free_space_grid
from sim_bridge.session import default_start
from sim_bridge.world_generator import generate_world

# Open space: distance from the robot centre to every wall and object part (m).
CLEARANCE = 1.2
CYCLE = ([Action.MOVE_FORWARD] + [Action.TURN_LEFT] * 6
         + [Action.MOVE_FORWARD] + [Action.TURN_RIGHT] * 6)

# Speed/acceleration profiles of the cmd_vel runs: base_controller and sim_bridge parameters.
# "default": config/base_controller.yaml and config/sim_bridge.yaml as shipped; "fast": what
# test/test_real_base.py runs with (a quick robot, for a whole-graph test of a few minutes).
PROFILES: dict[str, dict[str, list[str]]] = {
    "default": {"base_controller": [], "sim_bridge": []},
    "fast": {
        "base_controller": ["max_linear_speed:=0.8", "max_angular_speed:=3.0",
                            "linear_accel:=4.0", "angular_accel:=15.0", "approach_gain:=5.0",
                            "control_rate:=25.0", "safety_distance:=0.05",
                            "lateral_margin:=0.0", "near_range:=0.1"],
        "sim_bridge": ["max_linear:=1.0", "max_angular:=3.5", "camera_rate:=5.0",
                       "depth_min:=0.1"],
    },
}


def machine() -> str:
    """The machine the figures come from, with its load when the run began."""
    load = ", ".join(f"{v:.2f}" for v in os.getloadavg())
    return (f"{platform.platform()} | {platform.machine()} | {os.cpu_count()} CPUs | load "
            f"average {load} | Python {sys.version.split()[0]}")


def open_space_start(world_seed: int) -> tuple[float, float]:
    """The open-space free cell nearest the world's seeded start (see the docstring)."""
    world = generate_world(world_seed)
    sx, sy, _ = default_start(world, 0, world_seed)
    grid = free_space_grid(world, 0, resolution=0.05, robot_radius=CLEARANCE)
    rows, cols = np.nonzero(grid.free)
    if rows.size == 0:
        raise RuntimeError(f"world {world_seed} has no point {CLEARANCE} m from everything")
    xs, ys = grid.cell_centres()
    d = np.hypot(xs[rows, cols] - sx, ys[rows, cols] - sy)
    k = int(np.argmin(d))
    return float(xs[rows[k], cols[k]]), float(ys[rows[k], cols[k]])


@dataclass
class Sample:
    """One executed action: what it did to the ground-truth pose and how long it took."""

    action: Action
    seconds: float
    success: bool
    collided: bool
    along: float = math.nan  # forward: displacement along the start heading (m)
    across: float = math.nan  # forward: sideways displacement (m)
    turned: float = math.nan  # yaw change (rad, counter-clockwise)


@dataclass
class Run:
    """All samples of one mode/profile."""

    name: str
    samples: list[Sample] = field(default_factory=list)

    def of(self, action: Action) -> list[Sample]:
        """The successful samples of one action."""
        return [s for s in self.samples if s.action is action and s.success]


class Probe:
    """An rclpy node on a private context: the ground-truth pose by stamp, and service calls."""

    def __init__(self, name: str) -> None:
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.poses: dict[int, tuple[float, float, float]] = {}
        self.node.create_subscription(PoseStamped, "pose", self._on_pose,
                                      qos.SENSOR_SUB_RELIABLE)

    def _on_pose(self, msg: PoseStamped) -> None:
        t = pose_to_matrix(msg.pose)
        self.poses[stamp_to_ns(msg.header.stamp)] = (float(t[0, 3]), float(t[1, 3]), yaw_of(t))

    def wait(self, done: Callable[[], bool], timeout: float, what: str) -> None:
        """Spin until ``done()``; TimeoutError naming ``what`` after ``timeout`` seconds."""
        deadline = time.monotonic() + timeout
        while not done():
            if time.monotonic() > deadline:
                raise TimeoutError(f"timed out after {timeout:.0f} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.01)

    def spin_for(self, seconds: float) -> None:
        """Process callbacks for ``seconds`` (monotonic clock)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def call(self, client: Any, request: Any, timeout: float = 60.0) -> Any:
        """Call a service and return its answer."""
        self.wait(client.service_is_ready, timeout, f"service {client.srv_name}")
        future = client.call_async(request)
        self.wait(future.done, timeout, f"an answer from {client.srv_name}")
        return future.result()

    def pose_at(self, stamp_ns: int) -> tuple[float, float, float]:
        """The ground-truth base pose of the frame stamped ``stamp_ns`` (waits for it)."""
        self.wait(lambda: stamp_ns in self.poses, 10.0, f"the pose of frame {stamp_ns}")
        return self.poses[stamp_ns]

    def close(self) -> None:
        """Destroy the node and shut the private context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def measure(probe: Probe, client: Any, run: Run, cycles: int) -> None:
    """Execute ``cycles`` cycles through ``client``; each action measured from the ground
    truth of the frames its answer and the previous answer name. A STOP first gives the
    starting frame (in cmd_vel mode: taken at rest)."""
    deadline = time.monotonic() + 60.0
    first = probe.call(client, ExecuteAction.Request(action=int(Action.STOP)))
    while not first.success:  # the controller has no odometry or depth yet
        if time.monotonic() > deadline:
            raise RuntimeError(f"{client.srv_name} refused STOP: {first.message}")
        probe.spin_for(0.2)
        first = probe.call(client, ExecuteAction.Request(action=int(Action.STOP)))
    before = probe.pose_at(stamp_to_ns(first.stamp))
    for action in CYCLE * cycles:
        t0 = time.perf_counter()
        answer = probe.call(client, ExecuteAction.Request(action=int(action)))
        sample = Sample(action, time.perf_counter() - t0, bool(answer.success),
                        bool(answer.collided))
        run.samples.append(sample)
        if not answer.success:
            print(f"  {run.name}: {action.name} failed: {answer.message}")
            continue
        after = probe.pose_at(stamp_to_ns(answer.stamp))
        dx, dy = after[0] - before[0], after[1] - before[1]
        c, s = math.cos(before[2]), math.sin(before[2])
        sample.along, sample.across = dx * c + dy * s, -dx * s + dy * c
        sample.turned = wrap_angle(after[2] - before[2])
        before = after


@dataclass
class Processes:
    """Node processes of one measurement, output into a log folder."""

    log_dir: Path
    procs: list[subprocess.Popen[bytes]] = field(default_factory=list)

    def start(self, name: str, params: list[str]) -> None:
        """Start an installed executable with ``name:=value`` parameters."""
        cmd = [executable(name), "--ros-args"]
        for assignment in params:
            cmd += ["-p", assignment]
        log = (self.log_dir / f"{name}.log").open("ab")
        self.procs.append(subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT))

    def stop(self) -> None:
        """SIGINT (the nodes' clean exit) in reverse start order, each waited for; SIGKILL
        what is still there after 10 s. The base_controller (on sim time) goes before the
        sim_bridge: once /clock stops, it no longer wakes up to see the signal."""
        for proc in reversed(self.procs):
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        self.procs.clear()


def sim_params(args: argparse.Namespace, mode: str) -> list[str]:
    """sim_bridge parameters of both modes: world, resolution, the robot in open space."""
    return [f"world_seed:={args.seed}", f"width:={args.width}", f"height:={args.height}",
            "load_on_start:=false", f"mode:={mode}"]


def reset_open_space(probe: Probe, world_seed: int, start: tuple[float, float]) -> None:
    """Load the world with the robot at the open-space start, heading +x."""
    client = probe.node.create_client(SimReset, "sim/reset")
    answer = probe.call(client, SimReset.Request(world_seed=world_seed, use_start=True,
                                                 start_x=start[0], start_y=start[1],
                                                 start_yaw=0.0), 120.0)
    if not answer.success:
        raise RuntimeError(f"sim/reset: {answer.message}")


def cmd_vel_run(args: argparse.Namespace, profile: str, start: tuple[float, float],
                log_dir: Path) -> Run:
    """sim_bridge (cmd_vel) + base_controller as processes, actions through execute."""
    procs = Processes(log_dir)
    params = PROFILES[profile]
    procs.start("sim_bridge", sim_params(args, "cmd_vel") + params["sim_bridge"]
                + [f"odom_noise:={args.odom_noise}"])
    procs.start("base_controller", ["use_sim_time:=true"] + params["base_controller"])
    probe = Probe("bench_base")
    run = Run(f"cmd_vel/{profile}")
    try:
        reset_open_space(probe, args.seed, start)
        client = probe.node.create_client(ExecuteAction, "base_controller/execute")
        measure(probe, client, run, args.cycles)
    finally:
        probe.close()
        procs.stop()
    return run


def stepped_run(args: argparse.Namespace, start: tuple[float, float], log_dir: Path) -> Run:
    """sim_bridge in stepped mode, the same actions through sim/step."""
    procs = Processes(log_dir)
    procs.start("sim_bridge", sim_params(args, "stepped"))
    probe = Probe("bench_base")
    run = Run("stepped")
    try:
        reset_open_space(probe, args.seed, start)
        measure(probe, probe.node.create_client(ExecuteAction, "sim/step"), run, args.cycles)
    finally:
        probe.close()
        procs.stop()
    return run


def _stats(values: list[float]) -> str:
    if not values:
        return "n/a"
    mean = statistics.fmean(values)
    worst = max(values, key=abs)
    sd = statistics.pstdev(values) if len(values) > 1 else 0.0
    return f"mean {mean:+.4f}, sd {sd:.4f}, worst {worst:+.4f}"


def report(run: Run) -> None:
    """Print one run's figures."""
    failed = [s for s in run.samples if not s.success]
    collided = [s for s in run.samples if s.collided]
    print(f"{run.name}: {len(run.samples)} actions, {len(failed)} failed, "
          f"{len(collided)} blocked")
    for action, sign in ((Action.TURN_LEFT, 1.0), (Action.TURN_RIGHT, -1.0)):
        samples = run.of(action)
        errors = [math.degrees(sign * s.turned - TURN_ANGLE_RAD) for s in samples]
        times = [s.seconds for s in samples]
        print(f"  {action.name:12} n={len(samples):3}  turn error (deg): {_stats(errors)}; "
              f"time (s): median {_median(times)}, max {_max(times)}")
    samples = run.of(Action.MOVE_FORWARD)
    errors = [s.along - FORWARD_STEP_M for s in samples]
    drift = [s.across for s in samples]
    turn = [math.degrees(s.turned) for s in samples]
    times = [s.seconds for s in samples]
    print(f"  {'MOVE_FORWARD':12} n={len(samples):3}  forward error (m): {_stats(errors)}; "
          f"time (s): median {_median(times)}, max {_max(times)}")
    print(f"  {'':12}        sideways drift (m): {_stats(drift)}; heading change (deg): "
          f"{_stats(turn)}")
    every = [s.seconds for s in run.samples if s.success]
    print(f"  all actions: mean {statistics.fmean(every):.3f} s per action" if every else
          "  all actions: none succeeded")


def _median(values: list[float]) -> str:
    return f"{statistics.median(values):.3f}" if values else "n/a"


def _max(values: list[float]) -> str:
    return f"{max(values):.3f}" if values else "n/a"


def main() -> None:
    """Measure every profile in cmd_vel mode, then stepped mode; print machine and figures."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seed", type=int, default=4, help="generated world (default 4)")
    parser.add_argument("--cycles", type=int, default=4,
                        help="cycles of F, 6 L, F, 6 R per run (default 4)")
    parser.add_argument("--width", type=int, default=160)
    parser.add_argument("--height", type=int, default=120)
    parser.add_argument("--odom-noise", type=float, default=0.0,
                        help="sim_bridge odom_noise in cmd_vel mode (default 0: odom exact)")
    parser.add_argument("--profiles", default="default,fast",
                        help=f"comma-separated, of {', '.join(PROFILES)}")
    parser.add_argument("--domain-id", type=int,
                        default=int(os.environ.get("ROS_DOMAIN_ID", "37")))
    args = parser.parse_args()
    profiles = [p.strip() for p in args.profiles.split(",") if p.strip()]
    unknown = [p for p in profiles if p not in PROFILES]
    if unknown or args.cycles < 1:
        parser.error(f"unknown profiles {unknown}" if unknown else "--cycles must be >= 1")
    log_dir = Path(tempfile.mkdtemp(prefix="bench_base_"))
    os.environ.update(ros_environment(args.domain_id, log_dir))
    print(f"machine: {machine()}")
    start = open_space_start(args.seed)
    print(f"world {args.seed}, {args.width}x{args.height}, odom noise {args.odom_noise}, "
          f"open-space start ({start[0]:.2f}, {start[1]:.2f}), {args.cycles} cycles of "
          f"{len(CYCLE)} actions, ROS_DOMAIN_ID {args.domain_id}, logs in {log_dir}")
    for profile in profiles:
        settings = " ".join(PROFILES[profile]["base_controller"]
                            + PROFILES[profile]["sim_bridge"]) or "(shipped configs)"
        print(f"profile {profile}: {settings}")
        t0 = time.monotonic()
        report(cmd_vel_run(args, profile, start, log_dir))
        print(f"  run took {time.monotonic() - t0:.1f} s with start-up")
    t0 = time.monotonic()
    report(stepped_run(args, start, log_dir))
    print(f"  run took {time.monotonic() - t0:.1f} s with start-up")
    print(f"load average at the end: {', '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
