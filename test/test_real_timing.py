"""Topic level: mapping and memory as processes, fed a real camera's timing.

Colour is stamped 10-28 ms off the depth image (either side), camera_info and the camera
pose carry the depth stamp, and the detections of each frame, stamped with its colour
image's stamp, come 1 s (four frames) late. The camera drives 0.25 m per frame towards an
object 4 m ahead, so detections joined to the newest frame instead of their own would put
it 1 m too far. The test's frames start once both nodes integrated a warm-up frame.
"""

from __future__ import annotations

import math
import time

import numpy as np
from conftest import Probe, Processes, executable
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid
from oval_interfaces.msg import Detection, Detections, MemoryEntryArray
from sensor_msgs.msg import CameraInfo, Image, RegionOfInterest
from std_msgs.msg import Header

from oval_ros import qos
from oval_ros.geometry import CameraIntrinsics, camera_pose_matrix
from oval_ros.ros_convert import (
    intrinsics_to_camera_info,
    matrix_to_pose,
    numpy_to_image,
    seconds_to_stamp,
    stamp_to_ns,
)

INTR = CameraIntrinsics.from_hfov(160, 120, math.radians(79.0))
OBJECT_X = 4.0  # m, on the optical axis of every frame
STEP = 0.25  # s and m between frames
# Colour minus depth stamp per frame (s); the last is after its depth image, so nothing
# later is needed to decide that its colour is the nearest.
OFFSETS = (-0.028, 0.012, -0.02, 0.025, -0.01, 0.018, -0.015, 0.022)
DELAY = 4  # frames: detections come 1 s after their frame
WARM_UP_FRAMES = 40  # at most, one every 0.5 s until both nodes took one


def camera_x(k: int) -> float:
    return STEP * k


def test_offset_colour_and_late_detections_join_their_own_frame(
    processes: Processes, probe: Probe
) -> None:
    for name in ("mapping", "memory"):
        processes.start([executable(name), "--ros-args", "-p", "reliable_sensors:=true"],
                        name)
    node = probe.node
    pubs = {
        "rgb": node.create_publisher(Image, "camera/color/image_raw", qos.SENSOR_PUB),
        "depth": node.create_publisher(Image, "camera/depth/image_raw", qos.SENSOR_PUB),
        "info": node.create_publisher(CameraInfo, "camera/camera_info", qos.SENSOR_PUB),
        "pose": node.create_publisher(PoseStamped, "camera/pose", qos.SENSOR_PUB),
        "det": node.create_publisher(Detections, "detections", qos.SENSOR_PUB),
    }
    maps: list[int] = []

    def on_map(msg: OccupancyGrid) -> None:
        maps.append(stamp_to_ns(msg.header.stamp))
    node.create_subscription(OccupancyGrid, "map", on_map, qos.LATCHED)
    changes: list[MemoryEntryArray] = []
    node.create_subscription(MemoryEntryArray, "memory/changes", changes.append, qos.CHANGES)
    rgb = np.random.default_rng(0).integers(0, 255, (INTR.height, INTR.width, 3), np.uint8)

    def send_frame(t: float, offset: float, x: float) -> Header:
        """The camera's streams of one frame at ``x`` m; returns the colour header."""
        cam = Header(stamp=seconds_to_stamp(t), frame_id="camera_color_optical_frame")
        colour = Header(stamp=seconds_to_stamp(t + offset), frame_id=cam.frame_id)
        depth = np.full((INTR.height, INTR.width), OBJECT_X - x, np.float32)
        rgb_msg = numpy_to_image(rgb, "rgb8", colour)
        if offset < 0:  # the colour image, taken first, may come first too
            pubs["rgb"].publish(rgb_msg)
        pubs["pose"].publish(PoseStamped(header=Header(stamp=cam.stamp, frame_id="map"),
                                         pose=matrix_to_pose(camera_pose_matrix(
                                             x, 0.0, 0.0, 0.88, 0.0))))
        pubs["info"].publish(intrinsics_to_camera_info(INTR, cam))
        pubs["depth"].publish(numpy_to_image(depth, "32FC1", cam))
        if offset >= 0:
            pubs["rgb"].publish(rgb_msg)
        return colour

    def joined() -> list[int]:
        return [stamp_to_ns(c.header.stamp) for c in changes if c.entries]

    # Matching is per side: this node's writers may see the memory's readers long before
    # those readers match the writers (seen under load), and frames sent in between are
    # gone once the writers' history moves on. So a frame without detections is resent
    # until both nodes integrated one; the test's frames come after it.
    warm_up: list[int] = []
    last_send = [-math.inf]

    def connected() -> bool:
        if any(t in maps and t in {stamp_to_ns(c.header.stamp) for c in changes}
               for t in warm_up):
            return True
        if time.monotonic() - last_send[0] > 0.5 and len(warm_up) < WARM_UP_FRAMES:
            colour = send_frame(STEP * (len(warm_up) + 1), 0.0, 0.0)
            pubs["det"].publish(Detections(header=colour))
            warm_up.append(stamp_to_ns(colour.stamp))
            last_send[0] = time.monotonic()
        return False
    assert probe.wait(connected, 30), processes.log_text("memory")
    warm_up_log = len(processes.log_text("memory"))  # warm-up frames lost before it: fine
    start = 1.0 + STEP * WARM_UP_FRAMES

    def real_maps() -> list[int]:
        return [t for t in maps if t not in warm_up]

    depth_stamps: list[int] = []
    late: list[Detections] = []
    for k, offset in enumerate(OFFSETS):
        t = start + STEP * k
        colour = send_frame(t, offset, camera_x(k))
        depth_stamps.append(stamp_to_ns(seconds_to_stamp(t)))
        late.append(Detections(header=colour, detections=[Detection(
            label="red chair", score=0.9, box=RegionOfInterest(
                x_offset=70, y_offset=50, width=20, height=20))]))
        if k >= DELAY:
            pubs["det"].publish(late[k - DELAY])
        # Each frame is integrated before the next comes (the map grows with every one).
        assert probe.wait(lambda: len(real_maps()) == len(depth_stamps), 20), \
            processes.log_text("mapping")
    for detections in late[-DELAY:]:
        pubs["det"].publish(detections)

    assert probe.wait(lambda: len(joined()) == len(OFFSETS), 20), (
        joined(), processes.log_text("memory"))
    # Map and memory carry the depth stamps: the frames' identity navigation waits for.
    assert real_maps() == depth_stamps
    assert joined() == depth_stamps
    entries = [e for c in changes for e in c.entries]
    assert {e.label for e in entries} == {"red chair"}
    for entry in entries:
        assert abs(entry.position.x - OBJECT_X) < 0.1 and abs(entry.position.y) < 0.1
    log = processes.log_text("memory")[warm_up_log:]
    assert "unjoined_detections" not in log and "unmatched_stamp" not in log, log
