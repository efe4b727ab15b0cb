"""nav_msgs/Path <-> (N, 2) points (oval_ros.ros_convert) and the refusals at its border."""

from __future__ import annotations

import math

import numpy as np
import pytest
from nav_msgs.msg import Path
from std_msgs.msg import Header

from oval_ros.ros_convert import (
    MAX_COORDINATE,
    MAX_PATH_POSES,
    ConversionError,
    path_to_points,
    points_to_path,
)

POINTS = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]])


def test_round_trip_and_headings() -> None:
    msg = points_to_path(POINTS, Header(frame_id="odom"))
    assert np.array_equal(path_to_points(msg, "odom"), POINTS)
    q = msg.poses[1].pose.orientation  # heading to the next point: +y
    assert 2.0 * math.atan2(q.z, q.w) == pytest.approx(math.pi / 2.0)
    assert path_to_points(points_to_path(POINTS, Header()), "odom").shape == (3, 2)
    assert path_to_points(Path(), "odom").shape == (0, 2)


@pytest.mark.parametrize(("frame", "pose_frame"), [("map", ""), ("", "map"), ("odom", "x")])
def test_another_frame_is_refused(frame: str, pose_frame: str) -> None:
    msg = points_to_path(POINTS, Header(frame_id=frame))
    msg.poses[1].header.frame_id = pose_frame or frame
    with pytest.raises(ConversionError, match="frame"):
        path_to_points(msg, "odom")


@pytest.mark.parametrize("value", [math.nan, math.inf, 2.0 * MAX_COORDINATE])
def test_bad_coordinates_are_refused(value: float) -> None:
    msg = points_to_path(POINTS, Header(frame_id="odom"))
    msg.poses[2].pose.position.y = value
    with pytest.raises(ConversionError):
        path_to_points(msg, "odom")


def test_too_many_poses_are_refused() -> None:
    msg = points_to_path(np.zeros((MAX_PATH_POSES + 1, 2)), Header(frame_id="odom"))
    with pytest.raises(ConversionError, match="poses"):
        path_to_points(msg, "odom")
