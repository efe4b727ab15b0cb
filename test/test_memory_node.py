"""Topic level: the memory node as a process, fed frames + detections, queried by service."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from conftest import Probe, Processes, executable
from geometry_msgs.msg import PoseStamped
from oval_interfaces.msg import Detection, Detections, MemoryEntryArray
from oval_interfaces.srv import MemoryStore, QueryMemory, RejectMemoryEntry, RemoveMemoryEntry
from sensor_msgs.msg import CameraInfo, Image, RegionOfInterest
from std_msgs.msg import Header

from oval_ros import qos
from oval_ros.geometry import CameraIntrinsics, camera_pose_matrix
from oval_ros.ros_convert import (
    intrinsics_to_camera_info,
    matrix_to_pose,
    numpy_to_image,
    seconds_to_stamp,
)

INTR = CameraIntrinsics.from_hfov(160, 120, math.radians(79.0))


def make_publishers(probe: Probe) -> dict:
    node = probe.node
    return {
        "rgb": node.create_publisher(Image, "camera/color/image_raw", qos.SENSOR_PUB),
        "depth": node.create_publisher(Image, "camera/depth/image_raw", qos.SENSOR_PUB),
        "info": node.create_publisher(CameraInfo, "camera/camera_info", qos.SENSOR_PUB),
        "pose": node.create_publisher(PoseStamped, "camera/pose", qos.SENSOR_PUB),
        "det": node.create_publisher(Detections, "detections", qos.SENSOR_PUB),
    }


def send_frame(pubs: dict, t: float, detections: list[tuple[str, float, tuple]]) -> None:
    stamp = seconds_to_stamp(t)
    cam = Header(stamp=stamp, frame_id="camera_color_optical_frame")
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 255, (INTR.height, INTR.width, 3), dtype=np.uint8)
    depth = np.full((INTR.height, INTR.width), 2.0, np.float32)
    msg = Detections(header=cam)
    for label, score, (x, y, w, h) in detections:
        msg.detections.append(Detection(label=label, score=score, box=RegionOfInterest(
            x_offset=x, y_offset=y, width=w, height=h)))
    pubs["pose"].publish(PoseStamped(header=Header(stamp=stamp, frame_id="map"), pose=(
        matrix_to_pose(camera_pose_matrix(1.0, 0.0, 0.0, 0.88, 0.0)))))
    pubs["info"].publish(intrinsics_to_camera_info(INTR, cam))
    pubs["depth"].publish(numpy_to_image(depth, "32FC1", cam))
    pubs["rgb"].publish(numpy_to_image(rgb, "rgb8", cam))
    pubs["det"].publish(msg)


def start_memory(processes: Processes, db: Path, name: str) -> None:
    processes.start([executable("memory"), "--ros-args", "-p", f"db_path:={db}",
                     "-p", "reliable_sensors:=true", "-p", "scene_key:=flat_a"], name)


def test_insert_query_remove_and_restart(
    processes: Processes, probe: Probe, tmp_path: Path
) -> None:
    db = tmp_path / "memory.sqlite"
    start_memory(processes, db, "memory")
    pubs = make_publishers(probe)
    entries: list[MemoryEntryArray] = []
    probe.node.create_subscription(MemoryEntryArray, "memory/entries", entries.append,
                                   qos.LATCHED)
    assert probe.wait(lambda: all(p.get_subscription_count() for p in pubs.values()), 30)
    good = [("grey couch", 0.9, (60, 40, 40, 40)), ("white wall", 0.5, (0, 0, 160, 30))]
    bad = [("cup", float("nan"), (10, 10, 10, 10)), ("x" * 100_000, 0.8, (10, 10, 10, 10)),
           ("cup", 0.8, (500, 500, 10, 10)), ("cup", 0.8, (10, 10, 0, 0)), ("", 0.8, (1, 1, 5, 5))]
    t = [1.0]
    def until_entry() -> bool:
        if not entries or not entries[-1].entries:
            send_frame(pubs, t[0], good + bad)
            t[0] += 0.25
        return bool(entries and entries[-1].entries)
    assert probe.wait(until_entry, 30), processes.log_text("memory")
    [entry] = entries[-1].entries  # junk label and every malformed detection were dropped
    assert entry.label == "grey couch" and entry.scene_key == "flat_a"
    # X = camera at (1, 0, 0.88) looking along +x; the box centre is at 2 m depth.
    assert entry.position.x == np.float64(3.0) or abs(entry.position.x - 3.0) < 0.05
    assert abs(entry.position.z - 0.88) < 0.2

    query = probe.node.create_client(QueryMemory, "memory/query")
    found = probe.call(query, QueryMemory.Request(goal="sofa"))
    assert found.success and [e.id for e in found.entries] == [entry.id]
    assert "lexicon" in found.synonym_sources and "couch" in found.terms
    assert found.known and not found.modifiers
    # The resolution comes back whole: the modifiers the ranking preferred, and whether any
    # layer knew the goal (an unknown one is searched for as typed).
    grey = probe.call(query, QueryMemory.Request(goal="the grey sofa"))
    assert grey.known and list(grey.modifiers) == ["grey"] and grey.terms[0] == "sofa"
    odd = probe.call(query, QueryMemory.Request(goal="zorblax"))
    assert odd.success and not odd.known and list(odd.terms) == ["zorblax"], odd.message
    # A resolution the evidence does not single out names its competing concepts and
    # searches for all of them ("tube": the embedding's bathtub, with tv close behind).
    assert list(found.competing) == [] and list(odd.competing) == []
    tube = probe.call(query, QueryMemory.Request(goal="tube"))
    assert tube.success and list(tube.competing) == ["bathtub", "tv"], tube.message
    assert tube.terms[0] == "bathtub" and "tv" in tube.terms
    assert "ambiguous between bathtub and tv" in tube.message
    assert not probe.call(query, QueryMemory.Request(goal="cupboard")).entries
    refused = probe.call(query, QueryMemory.Request(goal="   "))
    assert not refused.success and "nothing to search for" in refused.message
    huge = probe.call(query, QueryMemory.Request(goal="cup " * 50_000))
    assert not huge.success and "longer than" in huge.message
    many = probe.call(query, QueryMemory.Request(goal="cup", synonyms=["mug"] * 1000))
    assert not many.success and "synonyms" in many.message
    log = processes.log_text("memory")
    assert "dropped input" in log

    # Restart: the committed entry is back from SQLite. The sensor publishers go first: they
    # are transient-local, so a restarted node would otherwise re-ingest their last frame.
    for pub in pubs.values():
        probe.node.destroy_publisher(pub)
    processes.stop_all()
    start_memory(processes, db, "memory_again")
    query2 = probe.node.create_client(QueryMemory, "memory/query")
    again = probe.call(query2, QueryMemory.Request(goal="couch"), timeout=30)
    assert [e.id for e in again.entries] == [entry.id]
    assert list(again.entries[0].labels) == ["grey couch"] and again.entries[0].extent > 0.0
    # "Entry N is not a sofa": its sofa evidence goes, the object stays (a real object).
    reject = probe.node.create_client(RejectMemoryEntry, "memory/reject")
    # Refusals first: they may be sent twice; the rejection itself must not be.
    assert not probe.call(reject, RejectMemoryEntry.Request(id=999, goal="sofa")).success
    answer = probe.call(reject, RejectMemoryEntry.Request(id=entry.id, goal="sofa",
                                                          synonyms=["couch"]), resend=None)
    assert answer.success and list(answer.discounted) == ["grey couch"], answer.message
    assert not probe.call(reject, RejectMemoryEntry.Request(id=entry.id, goal="wall")).success
    assert not probe.call(query2, QueryMemory.Request(goal="couch")).entries
    assert probe.wait(lambda: bool(entries) and any(
        e.rejections == 1 for e in entries[-1].entries), 30)
    remove = probe.node.create_client(RemoveMemoryEntry, "memory/remove")
    assert not probe.call(remove, RemoveMemoryEntry.Request(id=999)).success
    assert probe.call(remove, RemoveMemoryEntry.Request(id=entry.id), resend=None).success
    assert not probe.call(remove, RemoveMemoryEntry.Request(id=entry.id)).success
    save = probe.node.create_client(MemoryStore, "memory/save")
    assert not probe.call(save, MemoryStore.Request(scene_key="other")).success
    assert probe.call(save, MemoryStore.Request(scene_key="")).success
