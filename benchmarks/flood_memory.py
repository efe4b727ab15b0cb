"""Flood the memory node with a camera's full stream: frames handled, lag and RSS over time.

Starts the installed ``memory`` node (its shipped defaults: best-effort sensor
subscriptions, system clock; ``--reliable`` for reliable ones) and publishes, from this
process, a 640x480 frame at 30 Hz for ``--duration`` seconds: colour, depth (32FC1),
camera_info, camera pose and detections with one stamp (the system clock, as a robot's
drivers stamp). The camera pans slowly so that the detections keep hitting the same few
objects. Every ``--every`` seconds it prints the frames published and handled in the
period (a frame is handled when memory/changes comes out with its stamp), the lag (frames
published after the newest handled one) and the memory process's resident set size.

Run: source scripts/env.sh && python benchmarks/flood_memory.py [--duration 180]
     [--every 30] [--rate 30] [--width 640 --height 480] [--reliable] [--domain-id 88]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped
from oval_interfaces.msg import Detection, Detections, MemoryEntryArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import RegionOfInterest
from std_msgs.msg import Header

from oval_ros import qos
from oval_ros.geometry import CameraIntrinsics, camera_pose_matrix
from oval_ros.mission.graph import executable, ros_environment
from oval_ros.robot import DEFAULT_ROBOT
from oval_ros.ros_convert import (
    intrinsics_to_camera_info,
    matrix_to_pose,
    ns_to_stamp,
    numpy_to_image,
    stamp_to_ns,
)

CAMERA_FRAME, MAP_FRAME = "camera_color_optical_frame", "map"
LABELS = ("cup", "chair", "potted plant", "tv")


@dataclass
class Period:
    """One reporting period."""

    t_end: float
    published: int
    handled: int
    lag_frames: int
    rss_mb: float
    entries: int


def machine() -> str:
    """The machine the figures come from."""
    load = " ".join(f"{v:.1f}" for v in os.getloadavg())
    return (f"{platform.machine()} | {' '.join(platform.uname()[:3])} | {os.cpu_count()} "
            f"CPUs | Python {sys.version.split()[0]} | load {load}")


def rss_mb(pid: int) -> float:
    """Resident set size of a process (MB), 0 when it is gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return 0.0


class Camera:
    """Pre-built messages of one frame size; only stamps and the pose change per frame."""

    def __init__(self, width: int, height: int) -> None:
        self.k = CameraIntrinsics.from_hfov(width, height, DEFAULT_ROBOT.sensor.hfov)
        header = Header(frame_id=CAMERA_FRAME)
        rng = np.random.default_rng(5)
        rgb = rng.integers(0, 255, (height, width, 3), dtype=np.uint8)
        v = np.arange(height, dtype=np.float64)[:, None]
        ray_down = (v - self.k.cy) / self.k.fy
        floor = np.where(ray_down > 0,
                         DEFAULT_ROBOT.camera.height / np.maximum(ray_down, 1e-9), np.inf)
        depth = np.broadcast_to(np.minimum(floor, 2.5), (height, width)).astype(np.float32)
        self.rgb = numpy_to_image(rgb, "rgb8", header)
        self.depth = numpy_to_image(depth, "32FC1", header)
        self.info = intrinsics_to_camera_info(self.k, header)
        w, h = width // 8, height // 6
        self.detections = [
            Detection(label=label, score=0.7 + 0.05 * i, box=RegionOfInterest(
                x_offset=(2 * i + 1) * w, y_offset=2 * h, width=w, height=h))
            for i, label in enumerate(LABELS)]

    def messages(self, stamp_ns: int, yaw: float) -> dict[str, Any]:
        """The frame stamped ``stamp_ns`` with the camera at ``yaw``."""
        stamp = ns_to_stamp(stamp_ns)
        for msg in (self.rgb, self.depth, self.info):
            msg.header.stamp = stamp
        cam = Header(stamp=stamp, frame_id=CAMERA_FRAME)
        pose = PoseStamped(header=Header(stamp=stamp, frame_id=MAP_FRAME),
                           pose=matrix_to_pose(camera_pose_matrix(
                               0.0, 0.0, yaw, DEFAULT_ROBOT.camera.height, 0.0)))
        return {"camera/color/image_raw": self.rgb, "camera/depth/image_raw": self.depth,
                "camera/camera_info": self.info, "camera/pose": pose,
                "detections": Detections(header=cam, detections=self.detections)}


def flood(args: argparse.Namespace) -> list[Period]:
    """Run the memory node under the flood; the periods' figures."""
    work = Path(tempfile.mkdtemp(prefix="oval_flood_"))
    env = ros_environment(args.domain_id, work / "log")
    log = (work / "memory.log").open("wb")
    proc = subprocess.Popen(
        [executable("memory"), "--ros-args", "-p", f"db_path:={work / 'memory.sqlite'}",
         "-p", f"reliable_sensors:={str(args.reliable).lower()}"],
        stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True)
    context = Context()
    rclpy.init(context=context, domain_id=args.domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("flood_probe", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    handled: list[int] = []
    entries = [0]

    def on_snapshot(msg: MemoryEntryArray) -> None:
        entries[0] = len(msg.entries)

    def on_change(msg: MemoryEntryArray) -> None:
        if msg.header.stamp.sec or msg.header.stamp.nanosec:  # not the start-up message
            handled.append(stamp_to_ns(msg.header.stamp))

    node.create_subscription(MemoryEntryArray, "memory/entries", on_snapshot, qos.LATCHED)
    node.create_subscription(MemoryEntryArray, "memory/changes", on_change, qos.CHANGES)
    camera = Camera(args.width, args.height)
    pubs = {topic: node.create_publisher(type(msg), topic, qos.SENSOR_PUB)
            for topic, msg in camera.messages(0, 0.0).items()}
    periods: list[Period] = []
    try:
        deadline = time.monotonic() + 60.0
        while not all(node.count_subscribers(t) for t in pubs):
            if time.monotonic() > deadline or proc.poll() is not None:
                raise RuntimeError(f"memory node not subscribed; log in {work}")
            executor.spin_once(timeout_sec=0.1)
        published: list[int] = []
        period_s = 1.0 / args.rate
        start = time.monotonic()
        next_frame, next_report = start, start + args.every
        counted = 0
        while len(periods) < math.ceil(args.duration / args.every):
            now = time.monotonic()
            if now >= next_frame:
                stamp = time.time_ns()
                yaw = 0.3 * math.sin(0.2 * (now - start))
                for topic, msg in camera.messages(stamp, yaw).items():
                    pubs[topic].publish(msg)
                published.append(stamp)
                # A late publisher does not catch up in a burst: a camera drops frames.
                next_frame = max(next_frame + period_s, now)
            if now >= next_report:
                newest = max(handled, default=0)
                periods.append(Period(
                    round(now - start, 1), len(published) - sum(p.published for p in periods),
                    len(handled) - counted, sum(1 for s in published if s > newest),
                    round(rss_mb(proc.pid), 1), entries[0]))
                counted = len(handled)
                print(f"  {periods[-1]}", flush=True)
                next_report += args.every
            executor.spin_once(timeout_sec=max(0.0, min(next_frame, next_report)
                                               - time.monotonic()))
    finally:
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()
        proc.terminate()
        proc.wait(timeout=30)
        log.close()
    return periods


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=180.0, help="seconds of flood")
    p.add_argument("--every", type=float, default=30.0, help="seconds per reported period")
    p.add_argument("--rate", type=float, default=30.0, help="frames per second")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--domain-id", type=int, default=88)
    p.add_argument("--reliable", action="store_true",
                   help="the memory node subscribes reliably (reliable_sensors:=true)")
    p.add_argument("--json", type=Path, default=None, help="write the periods here")
    args = p.parse_args(argv)
    if not (0 <= args.domain_id <= 101 and args.rate > 0 and args.every > 0):
        p.error("--domain-id must be in 0..101, --rate and --every > 0")
    print(f"machine: {machine()}", flush=True)
    print(f"flood: {args.width}x{args.height} at {args.rate:g} Hz for {args.duration:g} s, "
          f"a line every {args.every:g} s, memory subscribing "
          f"{'reliably' if args.reliable else 'best effort (the default)'}", flush=True)
    periods = flood(args)
    print("\n| t (s) | frames published | frames handled | lag (frames) | RSS (MB) | entries |")
    print("|---|---|---|---|---|---|")
    for r in periods:
        print(f"| {r.t_end:.0f} | {r.published} | {r.handled} | {r.lag_frames} | "
              f"{r.rss_mb:.0f} | {r.entries} |")
    print(f"machine at the end: {machine()}")
    if args.json is not None:
        args.json.write_text(json.dumps([asdict(r) for r in periods], indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
