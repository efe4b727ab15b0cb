"""ros_convert refuses what no core may size an array from: non-finite values, inconsistent
sizes, unbounded dimensions (no ROS context needed)."""

from __future__ import annotations

import array
import math

import numpy as np
import pytest
from oval_interfaces.msg import Frontier as FrontierMsg
from oval_interfaces.msg import FrontierArray
from oval_interfaces.msg import MemoryEntry as MemoryEntryMsg
from sensor_msgs.msg import Image
from std_msgs.msg import Header

from oval_ros.geometry import CameraIntrinsics
from oval_ros.mapping.obstacle_map import OccupancyExport
from oval_ros.memory.feed import MemoryUpdate
from oval_ros.ros_convert import (
    MAX_IMAGE_SIDE,
    ConversionError,
    camera_info_to_intrinsics,
    depth_to_metres,
    image_to_numpy,
    intrinsics_to_camera_info,
    msg_to_entry,
    msg_to_frontiers,
    msg_to_occupancy,
    msg_to_update,
    numpy_to_image,
    occupancy_to_msg,
    update_to_msg,
)

HEADER = Header(frame_id="map")


def grid(resolution: float = 0.05) -> object:
    data = np.zeros((4, 5), dtype=np.int8)
    data[0, 0], data[1, 1] = 100, -1
    return occupancy_to_msg(OccupancyExport(data, (-1.0, 2.0), resolution), HEADER)


def test_a_valid_grid_converts() -> None:
    occ = msg_to_occupancy(grid())
    assert occ.data.shape == (4, 5) and occ.origin == (-1.0, 2.0)
    assert occ.data[0, 0] == 100 and occ.data[1, 1] == -1
    assert occ.resolution == pytest.approx(0.05)


@pytest.mark.parametrize("resolution", [0.0, -0.05, math.nan, math.inf, 1e-30, 1e-4, 1e3])
def test_grid_resolutions_outside_the_map_file_range_are_refused(resolution: float) -> None:
    with pytest.raises(ConversionError, match="resolution"):
        msg_to_occupancy(grid(resolution))


def test_grid_sizes_origins_rotations_and_values_are_checked() -> None:
    msg = grid()
    msg.info.width = 6  # data no longer matches
    with pytest.raises(ConversionError, match="cells, expected"):
        msg_to_occupancy(msg)
    msg = grid()
    msg.info.width, msg.info.height = 2**20, 2**20
    with pytest.raises(ConversionError, match="exceeds"):
        msg_to_occupancy(msg)
    for x in (math.nan, math.inf, 1e5):
        msg = grid()
        msg.info.origin.position.x = x
        with pytest.raises(ConversionError, match="origin"):
            msg_to_occupancy(msg)
    for w, z in ((math.nan, 0.0), (1.0, math.nan), (0.0, 1.0), (2.0, 0.0)):
        msg = grid()
        msg.info.origin.orientation.w, msg.info.origin.orientation.z = w, z
        with pytest.raises(ConversionError, match="rotated"):
            msg_to_occupancy(msg)
    msg = grid()
    msg.info.origin.orientation.w = -1.0  # the identity too
    assert msg_to_occupancy(msg).origin == (-1.0, 2.0)
    msg = grid()
    msg.data = array.array("b", [101] + [0] * 19)
    with pytest.raises(ConversionError, match="-1"):
        msg_to_occupancy(msg)


INTR = CameraIntrinsics.from_hfov(64, 48, math.radians(79.0))


def info(**changes: float) -> object:
    msg = intrinsics_to_camera_info(INTR, HEADER)
    k = list(msg.k)
    for i, v in changes.items():
        k[int(i[1:])] = v
    msg.k = k
    return msg


def test_valid_camera_info_converts_up_to_a_170_degree_view() -> None:
    assert camera_info_to_intrinsics(info()) == INTR
    wide = CameraIntrinsics.from_hfov(64, 48, math.radians(170.0))
    assert camera_info_to_intrinsics(intrinsics_to_camera_info(wide, HEADER)) == wide


@pytest.mark.parametrize("changes,match", [
    ({"k0": math.nan}, "pinhole"), ({"k0": -1.0}, "pinhole"), ({"k4": 0.0}, "pinhole"),
    ({"k8": 0.0}, "pinhole"), ({"k6": 1.0}, "pinhole"),
    ({"k2": -1.0}, "principal point"), ({"k5": 1e6}, "principal point"),
    ({"k0": 1e-6}, "field of view"), ({"k4": 1.0}, "field of view"),
])
def test_camera_info_that_is_no_bounded_pinhole_is_refused(
    changes: dict[str, float], match: str
) -> None:
    with pytest.raises(ConversionError, match=match):
        camera_info_to_intrinsics(info(**changes))


def test_camera_info_sizes_distortion_binning_and_roi_are_checked() -> None:
    msg = info()
    msg.width = MAX_IMAGE_SIDE + 1
    with pytest.raises(ConversionError, match="at most"):
        camera_info_to_intrinsics(msg)
    msg = info()
    msg.d = [math.nan] * 5
    with pytest.raises(ConversionError, match="distorted"):
        camera_info_to_intrinsics(msg)
    msg = info()
    msg.binning_x = 2
    with pytest.raises(ConversionError, match="binned"):
        camera_info_to_intrinsics(msg)
    msg = info()
    msg.roi.width = 10
    with pytest.raises(ConversionError, match="region of interest"):
        camera_info_to_intrinsics(msg)


def test_images_wider_than_the_bound_are_refused_before_any_copy() -> None:
    msg = Image(height=1, width=MAX_IMAGE_SIDE + 1, encoding="mono8",
                step=MAX_IMAGE_SIDE + 1, data=bytes(MAX_IMAGE_SIDE + 1))
    with pytest.raises(ConversionError, match="at most"):
        image_to_numpy(msg)


def test_negative_depths_become_invalid_and_infinities_stay() -> None:
    depth = np.array([[1.5, -2.0, -np.inf, np.inf, np.nan, 0.0]], dtype=np.float32)
    out = depth_to_metres(numpy_to_image(depth, "32FC1", HEADER))
    assert out[0, 0] == 1.5 and math.isnan(out[0, 1]) and out[0, 2] == -np.inf
    assert out[0, 3] == np.inf and math.isnan(out[0, 4]) and out[0, 5] == 0.0


def entry(**fields: object) -> MemoryEntryMsg:
    e = MemoryEntryMsg(id=3, label="cup", labels=["cup"], label_weights=[1.0], confidence=0.5,
                       extent=0.2, histogram=[0.5, 0.5], histogram_bins=[2, 1, 1])
    for name, value in fields.items():
        setattr(e, name, value)
    return e


def test_entries_with_invalid_numbers_are_refused() -> None:
    assert msg_to_entry(entry()).label == "cup"
    for fields in ({"confidence": math.nan}, {"confidence": 1.5}, {"extent": -1.0},
                   {"extent": math.inf}, {"histogram": [math.nan, 0.5]},
                   {"histogram": [-0.1, 1.1]}):
        with pytest.raises(ConversionError):
            msg_to_entry(entry(**fields))
    far = entry()
    far.position.x = 1e6
    with pytest.raises(ConversionError, match="far"):
        msg_to_entry(far)


def test_memory_updates_round_trip_and_a_bad_entry_does_not_void_the_rest() -> None:
    good = msg_to_entry(entry())
    update = MemoryUpdate(2**63 - 1, 7, False, 12_250_000_000, (good,), (3, 4))
    msg = update_to_msg(update, "map", (8, 8, 4))
    assert msg.header.frame_id == "map" and msg.header.stamp.sec == 12
    back, errors = msg_to_update(msg)
    assert errors == [] and (back.session, back.revision, back.full, back.stamp) == (
        2**63 - 1, 7, False, 12_250_000_000)
    assert [e.label for e in back.entries] == ["cup"] and back.removed == (3, 4)
    bad = entry(confidence=math.nan)
    msg.entries = [bad, *msg.entries]
    back, errors = msg_to_update(msg)
    assert len(errors) == 1 and [e.label for e in back.entries] == ["cup"]


def test_frontiers_far_away_or_not_finite_are_left_out() -> None:
    msg = FrontierArray(header=HEADER)
    for i, x in enumerate((1.0, math.nan, math.inf, 1e6, -3.0)):
        f = FrontierMsg(id=i, size=10)
        f.position.x, f.position.y = x, 0.5
        msg.frontiers.append(f)
    assert [f.id for f in msg_to_frontiers(msg)] == [0, 4]
