"""The map -> odom transform of a continuous-mode path (no ROS)."""

from __future__ import annotations

import math

import numpy as np

from oval_ros.localisation.pose_track import PoseSample
from oval_ros.navigation.odom_link import OdomLink

NS = 1_000_000_000


def _sample(stamp_s: float, x: float, y: float, yaw: float) -> PoseSample:
    q = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
    return PoseSample(round(stamp_s * NS), np.array([x, y, 0.0]), q)


def test_identical_frames_leave_the_path_as_it_is() -> None:
    link = OdomLink()
    link.add(_sample(1.0, 0.0, 0.0, 0.0))
    link.add(_sample(1.1, 0.1, 0.0, 0.0))
    path = np.array([[0.05, 0.0], [1.0, 2.0]])
    out = link.to_odom(path, round(1.05 * NS), (0.05, 0.0, 0.0))
    assert isinstance(out, np.ndarray)
    np.testing.assert_allclose(out, path, atol=1e-9)


def test_a_localised_map_is_rotated_and_shifted_into_odom() -> None:
    # The base stands at odom (1, 0) facing +x; the localiser puts it at map (5, 5) facing +y.
    link = OdomLink()
    link.add(_sample(2.0, 1.0, 0.0, 0.0))
    link.add(_sample(2.1, 1.0, 0.0, 0.0))
    # One metre ahead of the base on the map (map +y) is one metre ahead in odom (odom +x).
    out = link.to_odom(np.array([[5.0, 6.0], [4.0, 5.0]]), round(2.05 * NS),
                       (5.0, 5.0, math.pi / 2))
    assert isinstance(out, np.ndarray)
    np.testing.assert_allclose(out, [[2.0, 0.0], [1.0, 1.0]], atol=1e-9)


def test_no_odometry_around_the_stamp_is_a_reason_not_a_guess() -> None:
    link = OdomLink()
    assert "no odometry" in str(link.to_odom(np.zeros((1, 2)), NS, (0.0, 0.0, 0.0)))
    link.add(_sample(1.0, 0.0, 0.0, 0.0))
    link.add(_sample(1.1, 0.0, 0.0, 0.0))
    late = link.to_odom(np.zeros((1, 2)), 3 * NS, (0.0, 0.0, 0.0))
    assert isinstance(late, str) and "newer than the newest odometry" in late
