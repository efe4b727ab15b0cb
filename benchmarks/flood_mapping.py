"""Flood the mapping node with a camera's depth stream: frames handled per period, lag, RSS.

Starts the installed ``mapping`` node (its shipped defaults, best-effort sensor
subscriptions, system clock; ``--stride`` sets its pixel_stride) and publishes, from this
process, a depth frame (32FC1) + camera_info + camera/pose with one stamp at ``--rate`` Hz
for ``--duration`` seconds. The depth images are rendered analytically before the flood
(oval_testing.synthetic: a 6 x 6 m room with a doorway and a pillar) for a camera
turning on the spot, so every frame is a real view that changes the map. A frame is handled
when a ``map`` comes out with its stamp; every ``--every`` seconds the script prints the
frames published and handled in the period, the lag (frames published after the newest
handled one) and the mapping process's resident set size.

Run: source scripts/env.sh && python benchmarks/flood_mapping.py [--duration 90]
     [--every 30] [--rate 30] [--width 640 --height 480] [--stride 1] [--domain-id 59]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

from flood import Period, flood, machine
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid
from rclpy.node import Node
from std_msgs.msg import Header

# oval_testing (test support, never installed) lives at the repository root.
sys.path.append(str(Path(__file__).resolve().parents[1]))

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
from oval_testing.synthetic import Wall, box_room, render_depth

CAMERA_FRAME, MAP_FRAME = "camera_depth_optical_frame", "map"
N_VIEWS = 72  # one turn in 5 degree steps


class TurningCamera:
    """Pre-built depth, camera_info and pose messages of a camera turning on the spot."""

    def __init__(self, width: int, height: int) -> None:
        k = CameraIntrinsics.from_hfov(width, height, DEFAULT_ROBOT.sensor.hfov)
        walls = [*box_room(-2.975, -2.975, 6.0, 1.0), Wall(1.0, 0.5, 1.3, 0.6, 1.2)]
        header = Header(frame_id=CAMERA_FRAME)
        self.info = intrinsics_to_camera_info(k, header)
        self.views = []
        for i in range(N_VIEWS):
            t = camera_pose_matrix(0.1, -0.2, 2.0 * math.pi * i / N_VIEWS,
                                   DEFAULT_ROBOT.camera.height, DEFAULT_ROBOT.camera.tilt)
            self.views.append((numpy_to_image(render_depth(walls, k, t), "32FC1",
                                              Header(frame_id=CAMERA_FRAME)),
                               matrix_to_pose(t)))

    def messages(self, stamp_ns: int, index: int) -> dict[str, Any]:
        """Frame ``index`` (cycling through the turn) stamped ``stamp_ns``."""
        stamp = ns_to_stamp(stamp_ns)
        depth, pose = self.views[index % N_VIEWS]
        depth.header.stamp = stamp
        self.info.header.stamp = stamp
        return {"camera/depth/image_raw": depth, "camera/camera_info": self.info,
                "camera/pose": PoseStamped(header=Header(stamp=stamp, frame_id=MAP_FRAME),
                                           pose=pose)}


def flood_mapping(args: argparse.Namespace) -> list[Period]:
    """Run the mapping node under the flood; the periods' figures."""
    work = Path(tempfile.mkdtemp(prefix="oval_flood_mapping_"))
    camera = TurningCamera(args.width, args.height)

    def watch(node: Node, handled: list[int]) -> Callable[[], int | None]:
        def on_map(msg: OccupancyGrid) -> None:
            stamp = stamp_to_ns(msg.header.stamp)
            if stamp and (not handled or stamp != handled[-1]):
                handled.append(stamp)
        node.create_subscription(OccupancyGrid, "map", on_map, qos.LATCHED)
        return lambda: None

    command = [executable("mapping"), "--ros-args", "-p", f"pixel_stride:={args.stride}",
               "-p", f"map_dir:={work / 'maps'}"]
    return flood(command, work, args.domain_id,
                 lambda stamp, index, _: camera.messages(stamp, index), watch,
                 args.duration, args.every, args.rate)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=90.0, help="seconds of flood")
    p.add_argument("--every", type=float, default=30.0, help="seconds per reported period")
    p.add_argument("--rate", type=float, default=30.0, help="frames per second")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--stride", type=int, default=1, help="the node's pixel_stride")
    p.add_argument("--domain-id", type=int, default=59)
    p.add_argument("--json", type=Path, default=None, help="write the periods here")
    args = p.parse_args(argv)
    if not (0 <= args.domain_id <= 101 and args.rate > 0 and args.every > 0
            and 1 <= args.stride <= 16):
        p.error("--domain-id must be in 0..101, --rate and --every > 0, --stride in 1..16")
    print(f"machine: {machine()}", flush=True)
    print(f"flood: {args.width}x{args.height} depth at {args.rate:g} Hz for "
          f"{args.duration:g} s, mapping pixel_stride {args.stride}, a line every "
          f"{args.every:g} s", flush=True)
    periods = flood_mapping(args)
    print("\n| t (s) | frames published | frames handled | handled % | lag (frames) | RSS (MB) |")
    print("|---|---|---|---|---|---|")
    for r in periods:
        share = 100.0 * r.handled / max(r.published, 1)
        print(f"| {r.t_end:.0f} | {r.published} | {r.handled} | {share:.1f} | "
              f"{r.lag_frames} | {r.rss_mb:.0f} |")
    print(f"machine at the end: {machine()}")
    if args.json is not None:
        args.json.write_text(json.dumps([asdict(r) for r in periods], indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
