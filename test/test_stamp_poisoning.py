"""Process level: one far-future frame set, and a source whose time starts again, must not
stop the installed ``mapping`` and ``memory`` nodes from integrating later frames.

Both clock set-ups are run: the simulator's (``use_sim_time`` with ``/clock``, published
before each frame as ``sim_bridge`` does) and a real robot's (the nodes' system clock).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import Probe, Processes, clean_exit, executable
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid
from oval_interfaces.msg import Detection, Detections, MemoryEntryArray
from rclpy.publisher import Publisher
from rosgraph_msgs.msg import Clock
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
FUTURE = 1e6  # s: the poisoned set's lead
RESTART = 0.25  # s: the first stamp after the source's time began again


class Feeder:
    """Publishes complete frame sets for both nodes (and /clock in sim-time mode)."""

    def __init__(self, probe: Probe, sim_time: bool) -> None:
        node = probe.node
        self.pubs: dict[str, Publisher] = {
            "rgb": node.create_publisher(Image, "camera/color/image_raw", qos.SENSOR_PUB),
            "depth": node.create_publisher(Image, "camera/depth/image_raw", qos.SENSOR_PUB),
            "info": node.create_publisher(CameraInfo, "camera/camera_info", qos.SENSOR_PUB),
            "pose": node.create_publisher(PoseStamped, "camera/pose", qos.SENSOR_PUB),
            "det": node.create_publisher(Detections, "detections", qos.SENSOR_PUB),
        }
        self.clock = node.create_publisher(Clock, "/clock", qos.CLOCK) if sim_time else None
        v = np.arange(INTR.height, dtype=np.float64)[:, None]
        ray_down = (v - INTR.cy) / INTR.fy
        floor = np.where(ray_down > 0, 0.88 / np.maximum(ray_down, 1e-9), np.inf)
        # A wall 2 m ahead over a floor: the map gets occupied and free cells.
        self.depth = np.broadcast_to(np.minimum(floor, 2.0), (INTR.height, INTR.width)).astype(
            np.float32)
        self.rgb = np.random.default_rng(0).integers(
            0, 255, (INTR.height, INTR.width, 3), dtype=np.uint8)

    def matched(self) -> bool:
        """Both nodes subscribe to the shared streams, memory to its own, time to /clock."""
        shared = all(self.pubs[k].get_subscription_count() >= 2 for k in ("depth", "info",
                                                                          "pose"))
        own = all(self.pubs[k].get_subscription_count() >= 1 for k in ("rgb", "det"))
        clock = self.clock is None or self.clock.get_subscription_count() >= 2
        return shared and own and clock

    def send(self, t: float, clock: float | None = None) -> int:
        """One complete set stamped ``t`` s (``/clock`` at ``clock``, default ``t``, first);
        returns the stamp in ns."""
        if self.clock is not None:
            self.clock.publish(Clock(clock=seconds_to_stamp(t if clock is None else clock)))
        stamp = seconds_to_stamp(t)
        cam = Header(stamp=stamp, frame_id="camera_color_optical_frame")
        det = Detections(header=cam, detections=[Detection(
            label="grey couch", score=0.9,
            box=RegionOfInterest(x_offset=60, y_offset=40, width=40, height=40))])
        self.pubs["pose"].publish(PoseStamped(header=Header(stamp=stamp, frame_id="map"), pose=(
            matrix_to_pose(camera_pose_matrix(0.0, 0.0, 0.0, 0.88, 0.0)))))
        self.pubs["info"].publish(intrinsics_to_camera_info(INTR, cam))
        self.pubs["depth"].publish(numpy_to_image(self.depth, "32FC1", cam))
        self.pubs["rgb"].publish(numpy_to_image(self.rgb, "rgb8", cam))
        self.pubs["det"].publish(det)
        return stamp_to_ns(stamp)


@pytest.mark.parametrize("sim_time", [True, False], ids=["sim_time", "wall_clock"])
def test_future_stamps_are_refused_and_a_time_restart_resyncs(
    sim_time: bool, processes: Processes, probe: Probe, tmp_path: Path
) -> None:
    common = ["--ros-args", "-p", "reliable_sensors:=true",
              "-p", f"use_sim_time:={'true' if sim_time else 'false'}"]
    processes.start([executable("mapping"), *common, "-p", f"map_dir:={tmp_path}"], "mapping")
    processes.start([executable("memory"), *common, "-p", f"db_path:={tmp_path / 'm.sqlite'}",
                     "-p", "use_embedding:=false", "-p", "use_wordnet:=false"], "memory")
    feeder = Feeder(probe, sim_time)
    maps: list[OccupancyGrid] = []
    entries: list[MemoryEntryArray] = []  # snapshots
    changes: list[MemoryEntryArray] = []  # one per integrated frame
    probe.node.create_subscription(OccupancyGrid, "map", maps.append, qos.LATCHED)
    probe.node.create_subscription(MemoryEntryArray, "memory/entries", entries.append,
                                   qos.LATCHED)
    probe.node.create_subscription(MemoryEntryArray, "memory/changes", changes.append,
                                   qos.CHANGES)
    assert probe.wait(feeder.matched, 30), processes.log_text("memory")

    def map_stamps() -> set[int]:
        return {stamp_to_ns(m.header.stamp) for m in maps}

    def entry_stamps() -> set[int]:
        return {stamp_to_ns(m.header.stamp) for m in changes}

    def both_integrated(stamp_ns: int) -> bool:
        return stamp_ns in map_stamps() and stamp_ns in entry_stamps()

    def logged(text: str) -> bool:
        return all(text in processes.log_text(n) for n in ("mapping", "memory"))

    # Genuine stamps: sim time from 5 s in steps of 0.25 s, or the wall clock now (what a
    # real robot's drivers stamp with).
    sim_t = [5.0]

    def genuine_stamp() -> float:
        sim_t[0] += 0.25
        return sim_t[0] if sim_time else time.time()

    sent: list[int] = []
    last_send = [-math.inf]

    def send_until_integrated() -> bool:
        # Resent until both nodes matched and took one (twice a second: frames cost time).
        if not sent or not both_integrated(sent[-1]):
            if time.monotonic() - last_send[0] > 0.5:
                sent.append(feeder.send(genuine_stamp()))
                last_send[0] = time.monotonic()
        return bool(sent) and both_integrated(sent[-1])
    assert probe.wait(send_until_integrated, 30), (
        processes.log_text("mapping") + processes.log_text("memory"))

    # Poison: one complete set 1e6 s ahead of the clock. Both nodes refuse it, say so,
    # and integrate the next genuine set.
    now = sim_t[0] if sim_time else time.time()
    poisoned = feeder.send(now + FUTURE, clock=now)
    genuine = feeder.send(genuine_stamp())
    assert probe.wait(lambda: both_integrated(genuine), 20), (
        processes.log_text("mapping") + processes.log_text("memory"))
    assert poisoned not in map_stamps() | entry_stamps()
    assert probe.wait(lambda: logged("dropped input (future_stamp)"), 10), (
        processes.log_text("mapping") + processes.log_text("memory"))
    assert logged("ahead of the node's clock")
    assert not logged("time went back")

    # The source restarts: its time begins again near zero (sim_bridge restarted; in wall
    # clock mode a source that lost its clock). Both nodes reset and go on integrating.
    first = feeder.send(RESTART)
    assert probe.wait(lambda: both_integrated(first), 20), (
        processes.log_text("mapping") + processes.log_text("memory"))
    assert probe.wait(lambda: logged("resetting the frame synchroniser"), 10)
    assert logged("time went back from")
    second = feeder.send(RESTART + 0.25)
    assert probe.wait(lambda: both_integrated(second), 20)
    assert probe.wait(lambda: bool(entries) and stamp_to_ns(entries[-1].header.stamp) == second,
                      10), "the snapshot follows within snapshot_period"
    assert [e.label for e in entries[-1].entries] == ["grey couch"]
    codes = processes.stop_all()
    assert set(codes) == {"mapping", "memory"}, codes
    assert all(clean_exit(code, processes.log_text(name)) for name, code in codes.items()), codes
