"""Process level (issue 27): the memory node SIGKILLed right after a publication comes back
with every entry it had published (commit, then publish).

Frames stream in without waiting: pairs of cups side by side (two new entries), then a box
over both (a merge that absorbs one: a removal), each pair 10 m from the others. The probe
keeps the node's publications as a subscriber does (:class:`~oval_ros.memory.feed.MemoryFeed`)
and kills the node from the callback of the merge that brings its copy to KILL_AT entries,
while frames are still in flight. Restarted on the same database, the node's first snapshot
must hold every id of that copy. It may hold more (frames integrated after the last
publication seen); it can lose none legitimately, because a frame in flight only adds a
pair far from every entry of the copy or merges that new pair (killed from the callback of
a pair's new entries instead, a merge committed before the signal landed rightly removes
one of them from the file: what the SIGKILLed memory of the issue showed).
"""

from __future__ import annotations

import math
import signal
import subprocess
from pathlib import Path

import numpy as np
from conftest import Probe, Processes, executable
from geometry_msgs.msg import PoseStamped
from oval_interfaces.msg import Detection, Detections, MemoryEntryArray
from sensor_msgs.msg import CameraInfo, Image, RegionOfInterest
from std_msgs.msg import Header

from oval_ros import qos
from oval_ros.geometry import CameraIntrinsics, camera_pose_matrix
from oval_ros.memory.feed import MemoryFeed, MemoryUpdate
from oval_ros.robot import DEFAULT_ROBOT
from oval_ros.ros_convert import (
    intrinsics_to_camera_info,
    matrix_to_pose,
    msg_to_update,
    numpy_to_image,
    seconds_to_stamp,
)

INTR = CameraIntrinsics.from_hfov(160, 120, math.radians(79.0))
APART = [(40, 40, 20, 20), (62, 40, 20, 20)]  # two boxes: two entries
SPANNING = [(40, 40, 42, 20)]  # one box over both, a frame later: merged, one absorbed
KILL_AT = 4  # entries in the probe's copy when a merge's publication kills the node


def frame_messages(k: int) -> list[tuple[str, object]]:
    """Frame ``k``: a wall 1.5 m ahead of a camera 10 m further along x every two frames;
    even frames show two cups, odd ones one box over both."""
    stamp = seconds_to_stamp(1.0 + 0.25 * k)
    cam = Header(stamp=stamp, frame_id="camera_color_optical_frame")
    rgb = np.random.default_rng(k // 2).integers(0, 255, (INTR.height, INTR.width, 3),
                                                  dtype=np.uint8)
    depth = np.full((INTR.height, INTR.width), 1.5, np.float32)
    boxes = APART if k % 2 == 0 else SPANNING
    detections = Detections(header=cam, detections=[Detection(
        label="cup", score=0.9, box=RegionOfInterest(x_offset=x, y_offset=y, width=w,
                                                    height=h)) for x, y, w, h in boxes])
    pose = camera_pose_matrix(10.0 * (k // 2), 0.0, 0.0, DEFAULT_ROBOT.camera.height, 0.0)
    return [("pose", PoseStamped(header=Header(stamp=stamp, frame_id="map"),
                                 pose=matrix_to_pose(pose))),
            ("info", intrinsics_to_camera_info(INTR, cam)),
            ("depth", numpy_to_image(depth, "32FC1", cam)),
            ("rgb", numpy_to_image(rgb, "rgb8", cam)), ("det", detections)]


def start_memory(processes: Processes, db: Path, name: str) -> subprocess.Popen[bytes]:
    return processes.start([executable("memory"), "--ros-args", "-p", f"db_path:={db}",
                            "-p", "reliable_sensors:=true", "-p", "use_embedding:=false",
                            "-p", "scene_key:=kill"], name)


def test_sigkill_right_after_a_publication_loses_no_published_entry(
    processes: Processes, probe: Probe, tmp_path: Path
) -> None:
    db = tmp_path / "memory.sqlite"
    node = probe.node
    topics = {"rgb": (Image, "camera/color/image_raw"), "depth": (Image, "camera/depth/image_raw"),
              "info": (CameraInfo, "camera/camera_info"), "pose": (PoseStamped, "camera/pose"),
              "det": (Detections, "detections")}
    pubs = {k: node.create_publisher(cls, topic, qos.SENSOR_PUB)
            for k, (cls, topic) in topics.items()}
    proc = start_memory(processes, db, "memory")
    feed = MemoryFeed()
    snapshots: list[MemoryUpdate] = []  # every whole memory, any session
    killed: list[set[int]] = []  # the copy's ids when the node was killed

    def on_update(msg: MemoryEntryArray) -> None:
        update = msg_to_update(msg)[0]
        if update.full:
            snapshots.append(update)
        if killed:
            return
        feed.offer(update)
        if len(feed.entries) >= KILL_AT and update.removed:
            proc.send_signal(signal.SIGKILL)  # at once, in the publication's callback
            killed.append(set(feed.entries))

    for topic, profile in (("memory/entries", qos.LATCHED), ("memory/changes", qos.CHANGES)):
        node.create_subscription(MemoryEntryArray, topic, on_update, profile)
    assert probe.wait(lambda: all(p.get_subscription_count() for p in pubs.values()), 60), \
        processes.log_text("memory")
    sent = [0]

    def stream() -> bool:
        if not killed:  # one frame per spin: frames stay in flight when the kill comes
            for key, msg in frame_messages(sent[0]):
                pubs[key].publish(msg)
            sent[0] += 1
        return bool(killed)

    assert probe.wait(stream, 60), processes.log_text("memory")
    assert proc.wait(timeout=10) == -signal.SIGKILL
    # The copy saw absorptions (removals), or the test would not probe that path.
    assert max(killed[0]) > len(killed[0]), killed
    session = feed.session
    # The sensor publishers are transient-local: gone first, or the restarted node would
    # integrate their last frame before its first snapshot matters.
    for pub in pubs.values():
        node.destroy_publisher(pub)
    start_memory(processes, db, "memory_again")
    assert probe.wait(lambda: any(s.session != session for s in snapshots), 60), \
        processes.log_text("memory_again")
    first = next(s for s in snapshots if s.session != session)
    restored = {e.id for e in first.entries}
    assert killed[0] <= restored, (killed[0] - restored, processes.log_text("memory"))
