"""Topic level: the mapping node as a process, fed synthetic depth, pose and camera_info."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from conftest import Probe, Processes, executable
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid
from oval_interfaces.msg import FrontierArray
from oval_interfaces.srv import MapFile
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from oval_ros import qos
from oval_ros.geometry import CameraIntrinsics, camera_pose_matrix
from oval_ros.ros_convert import (
    intrinsics_to_camera_info,
    matrix_to_pose,
    numpy_to_image,
    seconds_to_stamp,
)

INTR = CameraIntrinsics.from_hfov(160, 120, math.radians(79.0))


def wall_depth(distance: float) -> np.ndarray:
    """A camera at 0.88 m facing a wall ``distance`` metres ahead, floor below."""
    v = np.arange(INTR.height, dtype=np.float64)[:, None]
    ray_down = (v - INTR.cy) / INTR.fy  # y per unit z
    floor_hit = np.where(ray_down > 0, 0.88 / np.maximum(ray_down, 1e-9), np.inf)
    return np.broadcast_to(np.minimum(floor_hit, distance), (INTR.height, INTR.width)).astype(
        np.float32
    )


def publish_frame(pubs: dict, t: float, depth: np.ndarray, encoding: str = "32FC1",
                  info: CameraIntrinsics = INTR) -> None:
    header = Header(stamp=seconds_to_stamp(t), frame_id="camera_color_optical_frame")
    pose = PoseStamped(header=Header(stamp=header.stamp, frame_id="map"),
                       pose=matrix_to_pose(camera_pose_matrix(0.0, 0.0, 0.0, 0.88, 0.0)))
    image = numpy_to_image(depth, "32FC1", header)
    image.encoding = encoding
    pubs["info"].publish(intrinsics_to_camera_info(info, header))
    pubs["pose"].publish(pose)
    pubs["depth"].publish(image)


def test_map_from_synthetic_frames_bad_input_and_files(
    processes: Processes, probe: Probe, tmp_path: Path
) -> None:
    proc = processes.start(
        [executable("mapping"), "--ros-args", "-p", "reliable_sensors:=true",
         "-p", f"map_dir:={tmp_path}"], "mapping")
    pubs = {
        "depth": probe.node.create_publisher(Image, "camera/depth/image_raw", qos.SENSOR_PUB),
        "info": probe.node.create_publisher(CameraInfo, "camera/camera_info", qos.SENSOR_PUB),
        "pose": probe.node.create_publisher(PoseStamped, "camera/pose", qos.SENSOR_PUB),
    }
    maps: list[OccupancyGrid] = []
    fronts: list[FrontierArray] = []
    probe.node.create_subscription(OccupancyGrid, "map", maps.append, qos.LATCHED)
    probe.node.create_subscription(FrontierArray, "frontiers", fronts.append, qos.LATCHED)
    assert probe.wait(lambda: all(p.get_subscription_count() for p in pubs.values()), 30)

    t = [1.0]
    def send_until_map() -> bool:
        if not maps:
            publish_frame(pubs, t[0], wall_depth(2.0))
            t[0] += 0.25
        return bool(maps)
    assert probe.wait(send_until_map, 30), processes.log_text("mapping")
    grid = maps[-1]
    assert grid.header.frame_id == "map" and grid.info.resolution == np.float32(0.05)
    data = np.asarray(grid.data, dtype=np.int8).reshape(grid.info.height, grid.info.width)
    assert (data == 100).sum() > 20 and (data == 0).sum() > 100
    # Occupied cells lie on the wall line x = 2.0 m.
    _, cols = np.nonzero(data == 100)
    xs = grid.info.origin.position.x + (cols + 0.5) * grid.info.resolution
    assert np.all(np.abs(xs - 2.0) < 0.1)
    good = data.copy()

    def stamps() -> set[float]:
        return {m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in maps}

    # Bad input: NaN/inf/negative depth, wrong encoding, size mismatch, pose jump.
    junk = np.full((INTR.height, INTR.width), np.nan, np.float32)
    junk[:10] = -1.0
    junk[10:20] = np.inf
    publish_frame(pubs, 10.0, junk, encoding="mono16")
    small = CameraIntrinsics.from_hfov(80, 60, math.radians(79.0))
    publish_frame(pubs, 10.25, wall_depth(2.0), info=small)
    # NaN / negative depth is valid input (no returns): the map stays consistent.
    publish_frame(pubs, 10.5, junk)
    assert probe.wait(lambda: 10.5 in stamps(), 60)
    assert proc.poll() is None
    assert not {10.0, 10.25} & stamps(), "a malformed frame must not produce a map"
    after = np.asarray(maps[-1].data, dtype=np.int8).reshape(
        maps[-1].info.height, maps[-1].info.width)
    assert (after == 100).sum() >= (good == 100).sum()
    assert "dropped input" in processes.log_text("mapping")

    # Save as Nav2 map_saver files, clear, load back: the same cells come back.
    saved = np.asarray(maps[-1].data, dtype=np.int8)
    save = probe.node.create_client(MapFile, "map/save")
    answer = probe.call(save, MapFile.Request(path=str(tmp_path / "flat"), overwrite=True))
    assert answer.success, answer.message
    assert (tmp_path / "flat.pgm").is_file() and (tmp_path / "flat.yaml").is_file()
    assert probe.call(probe.node.create_client(Trigger, "map/clear"), Trigger.Request()).success
    n = len(maps)
    load = probe.node.create_client(MapFile, "map/load")
    assert probe.call(load, MapFile.Request(path=str(tmp_path / "flat"))).success
    assert probe.wait(lambda: len(maps) > n, 30)
    assert np.array_equal(np.asarray(maps[-1].data, dtype=np.int8), saved)
    assert not probe.call(load, MapFile.Request(path=str(tmp_path / "missing"))).success
