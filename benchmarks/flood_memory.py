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
     [--every 30] [--rate 30] [--width 640 --height 480] [--reliable] [--domain-id 58]
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
from flood import Period, flood, machine
from geometry_msgs.msg import PoseStamped
from oval_interfaces.msg import Detection, Detections, MemoryEntryArray
from rclpy.node import Node
from sensor_msgs.msg import RegionOfInterest
from std_msgs.msg import Header

from oval_ros import qos
from oval_ros.geometry import CameraIntrinsics, camera_pose_matrix
from oval_ros.mission.graph import executable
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


def flood_memory(args: argparse.Namespace) -> list[Period]:
    """Run the memory node under the flood; the periods' figures (extra: memory entries)."""
    work = Path(tempfile.mkdtemp(prefix="oval_flood_"))
    camera = Camera(args.width, args.height)

    def watch(node: Node, handled: list[int]) -> Callable[[], int | None]:
        entries = [0]

        def on_snapshot(msg: MemoryEntryArray) -> None:
            entries[0] = len(msg.entries)

        def on_change(msg: MemoryEntryArray) -> None:
            if msg.header.stamp.sec or msg.header.stamp.nanosec:  # not the start-up message
                handled.append(stamp_to_ns(msg.header.stamp))

        node.create_subscription(MemoryEntryArray, "memory/entries", on_snapshot, qos.LATCHED)
        node.create_subscription(MemoryEntryArray, "memory/changes", on_change, qos.CHANGES)
        return lambda: entries[0]

    command = [executable("memory"), "--ros-args", "-p",
               f"db_path:={work / 'memory.sqlite'}",
               "-p", f"reliable_sensors:={str(args.reliable).lower()}"]
    return flood(command, work, args.domain_id,
                 lambda stamp, _, t: camera.messages(stamp, 0.3 * math.sin(0.2 * t)), watch,
                 args.duration, args.every, args.rate)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=180.0, help="seconds of flood")
    p.add_argument("--every", type=float, default=30.0, help="seconds per reported period")
    p.add_argument("--rate", type=float, default=30.0, help="frames per second")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--domain-id", type=int, default=58)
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
    periods = flood_memory(args)
    print("\n| t (s) | frames published | frames handled | lag (frames) | RSS (MB) | entries |")
    print("|---|---|---|---|---|---|")
    for r in periods:
        print(f"| {r.t_end:.0f} | {r.published} | {r.handled} | {r.lag_frames} | "
              f"{r.rss_mb:.0f} | {r.extra} |")
    print(f"machine at the end: {machine()}")
    if args.json is not None:
        args.json.write_text(json.dumps([asdict(r) for r in periods], indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
