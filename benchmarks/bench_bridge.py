"""Frames/s of the sim_bridge node vs bare p.getCameraImage on the same world and poses.

Two figures per resolution: (1) the node's step handler (render, convert, publish every
topic) in this process, interleaved step by step with a bare getCameraImage of the same
pose, so both run under the same load; (2) the full round trip through DDS from a client
in this process to a sim_bridge process until all three images have arrived.

Run: source scripts/env.sh && python benchmarks/bench_bridge.py [--seed 4] [--steps 60]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import pybullet as p
import rclpy
from oval_interfaces.srv import ExecuteAction
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import Image

from oval_ros import qos
from oval_ros.actions import Action
from oval_ros.mission.graph import executable, ros_environment
from oval_ros.ros_convert import stamp_to_ns


def machine() -> str:
    """The machine the figures come from."""
    return (f"{platform.machine()} | {' '.join(platform.uname()[:3])} | {os.cpu_count()} "
            f"CPUs | Python {sys.version.split()[0]}")


def spin_until(executor: SingleThreadedExecutor, done: Any, timeout: float = 30.0) -> None:
    """Spin until ``done()`` or fail after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while not done():
        if time.monotonic() > deadline:
            raise TimeoutError("no answer from sim_bridge")
        executor.spin_once(timeout_sec=0.01)


def handler_vs_bare(seed: int, width: int, height: int, steps: int) -> tuple[float, float]:
    """Median seconds of the node's step handler and of a bare render of the same pose."""
    from sim_bridge.node import SimBridge

    rclpy.init(args=["--ros-args", "-p", f"width:={width}", "-p", f"height:={height}",
                     "-p", "load_on_start:=false"])
    node = SimBridge()
    try:
        node.session.reset_world(seed, 0, None)
        sim = node.session.sim
        assert sim is not None
        handler, bare = [], []
        for k in range(steps):
            action = Action.TURN_LEFT if k % 3 else Action.MOVE_FORWARD
            t0 = time.perf_counter()
            node._on_step(ExecuteAction.Request(action=int(action)), ExecuteAction.Response())
            handler.append(time.perf_counter() - t0)
            view, proj = sim.camera_matrices()
            t0 = time.perf_counter()
            p.getCameraImage(width, height, view, proj, shadow=0,
                             renderer=p.ER_TINY_RENDERER, physicsClientId=sim.scene.client)
            bare.append(time.perf_counter() - t0)
        return statistics.median(handler[3:]), statistics.median(bare[3:])
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def bridge_rate(
    seed: int, width: int, height: int, steps: int, domain: int
) -> tuple[float, float, list[Any]]:
    """Median seconds per step through the node: until its answer (render, convert,
    publish) and until all three images arrived here (plus DDS transport and decoding)."""
    os.environ.update(ros_environment(domain, Path(tempfile.mkdtemp())))
    node_proc = subprocess.Popen(
        [executable("sim_bridge"), "--ros-args", "-p", f"world_seed:={seed}",
         "-p", f"width:={width}", "-p", f"height:={height}"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ctx = Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("bench_bridge", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    got: dict[str, set[int]] = {"rgb": set(), "depth": set(), "seg": set()}
    def recorder(stamps: set[int]) -> Any:
        return lambda msg: stamps.add(stamp_to_ns(msg.header.stamp))

    for key, topic in (("rgb", "camera/color/image_raw"), ("depth", "camera/depth/image_raw"),
                       ("seg", "camera/segmentation/image_raw")):
        node.create_subscription(Image, topic, recorder(got[key]), qos.SENSOR_SUB_RELIABLE)
    client = node.create_client(ExecuteAction, "sim/step")
    try:
        spin_until(ex, client.service_is_ready, 60.0)
        spin_until(ex, lambda: node.count_publishers("camera/depth/image_raw") > 0)
        answered, delivered, actions = [], [], []
        for k in range(steps):
            action = Action.TURN_LEFT if k % 3 else Action.MOVE_FORWARD
            t0 = time.perf_counter()
            future = client.call_async(ExecuteAction.Request(action=int(action)))
            spin_until(ex, future.done)
            answered.append(time.perf_counter() - t0)
            stamp = stamp_to_ns(future.result().stamp)
            spin_until(ex, lambda s=stamp: all(s in v for v in got.values()))
            delivered.append(time.perf_counter() - t0)
            actions.append(action)
        return statistics.median(answered[5:]), statistics.median(delivered[5:]), actions
    finally:
        node_proc.terminate()
        node_proc.wait()
        ex.shutdown()
        node.destroy_node()
        ctx.try_shutdown()


def main() -> None:
    """Print the figures and the machine."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seed", type=int, default=4)
    parser.add_argument("--steps", type=int, default=60)
    args = parser.parse_args()
    print(f"machine: {machine()}")
    domain = int(os.environ.get("ROS_DOMAIN_ID", "37"))
    for k, (width, height) in enumerate(((320, 240), (640, 480))):
        os.environ.update(ros_environment(domain + k, Path(tempfile.mkdtemp())))
        handler_s, bare_s = handler_vs_bare(args.seed, width, height, args.steps)
        print(f"{width}x{height}: bare getCameraImage {1 / bare_s:5.1f} frames/s; node step "
              f"handler (render + convert + publish) {1 / handler_s:5.1f} frames/s = "
              f"{bare_s / handler_s:.0%} of bare")
        answered_s, delivered_s, _ = bridge_rate(args.seed, width, height, args.steps,
                                                 domain + 2 + k)
        print(f"{'':9} over DDS: step answered {1 / answered_s:5.1f} frames/s, all images "
              f"received {1 / delivered_s:5.1f} frames/s = {bare_s / delivered_s:.0%} of bare")


if __name__ == "__main__":
    main()
