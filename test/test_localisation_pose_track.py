"""The pose track (no ROS): interpolation, extrapolation limits, localiser corrections and
the camera extrinsics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from oval_ros.geometry import base_pose_matrix, wrap_angle, yaw_of
from oval_ros.localisation.pose_track import (
    NS,
    Insert,
    PoseBuffer,
    PoseSample,
    PoseTracker,
    Status,
    TrackConfig,
    slerp,
)
from oval_ros.robot import DEFAULT_ROBOT, CameraMount, RobotDescription

MS = 1_000_000


def sample(stamp_ns: int, x: float, y: float, yaw: float) -> PoseSample:
    return PoseSample(stamp_ns, np.array([x, y, 0.0]),
                      np.array([math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0)]))


def xy_yaw(t: np.ndarray | None) -> tuple[float, float, float]:
    assert t is not None
    return float(t[0, 3]), float(t[1, 3]), yaw_of(t)


def test_exact_at_samples_and_linear_midway() -> None:
    buf = PoseBuffer(TrackConfig())
    a, b = sample(1 * NS, 1.0, 2.0, 0.2), sample(1 * NS + 20 * MS, 1.2, 1.9, 0.4)
    assert buf.add(a) is Insert.ADDED and buf.add(b) is Insert.ADDED
    at_a, at_b = buf.lookup(a.stamp_ns), buf.lookup(b.stamp_ns)
    assert at_a.status is Status.INTERPOLATED
    np.testing.assert_allclose(at_a.base, a.matrix(), atol=1e-12)
    np.testing.assert_allclose(at_b.base, b.matrix(), atol=1e-12)
    mid = buf.lookup(1 * NS + 5 * MS)  # a quarter of the way
    assert mid.ok
    np.testing.assert_allclose(xy_yaw(mid.base), (1.05, 1.975, 0.25), atol=1e-9)


def test_yaw_wrap_takes_the_short_way() -> None:
    buf = PoseBuffer(TrackConfig())
    buf.add(sample(0, 0.0, 0.0, math.pi - 0.1))
    buf.add(sample(20 * MS, 0.0, 0.0, -math.pi + 0.1))  # 0.2 rad on, across +-pi
    _, _, yaw = xy_yaw(buf.lookup(10 * MS).base)
    assert abs(wrap_angle(yaw - math.pi)) < 1e-9
    _, _, yaw = xy_yaw(buf.lookup(15 * MS).base)
    assert wrap_angle(yaw - (math.pi + 0.05)) == pytest.approx(0.0, abs=1e-9)


def test_slerp_of_opposite_signs_is_one_rotation() -> None:
    q = np.array([math.cos(0.3), 0.0, 0.0, math.sin(0.3)])
    np.testing.assert_allclose(abs(slerp(q, -q, 0.5) @ q), 1.0, atol=1e-12)


def test_extrapolation_limit() -> None:
    buf = PoseBuffer(TrackConfig(max_extrapolation=0.05))
    buf.add(sample(0, 0.0, 0.0, 0.0))
    buf.add(sample(20 * MS, 0.02, 0.0, 0.02))  # 1 m/s, 1 rad/s
    ahead = buf.lookup(40 * MS)
    assert ahead.status is Status.WAIT and not ahead.ok and ahead.ahead == pytest.approx(0.02)
    near = buf.lookup(40 * MS, extrapolate=True)
    assert near.status is Status.EXTRAPOLATED
    np.testing.assert_allclose(xy_yaw(near.base), (0.04, 0.0, 0.04), atol=1e-9)
    far = buf.lookup(71 * MS, extrapolate=True)
    assert far.status is Status.TOO_FAR_AHEAD and far.base is None
    assert "max_extrapolation" in far.reason


def test_reconfigured_limits_apply_to_the_next_lookup() -> None:
    track = PoseTracker(TrackConfig(max_extrapolation=0.05), DEFAULT_ROBOT,
                        localisation=False)
    track.add_odometry(sample(0, 0.0, 0.0, 0.0))
    track.add_odometry(sample(20 * MS, 0.02, 0.0, 0.0))
    assert track.lookup(120 * MS, extrapolate=True).status is Status.TOO_FAR_AHEAD
    track.reconfigure(TrackConfig(max_extrapolation=0.2))
    assert track.lookup(120 * MS, extrapolate=True).status is Status.EXTRAPOLATED
    assert track.config.max_extrapolation == 0.2


def test_a_single_sample_is_held_when_extrapolated() -> None:
    buf = PoseBuffer(TrackConfig())
    only = sample(0, 1.0, 1.0, 1.0)
    buf.add(only)
    np.testing.assert_allclose(buf.lookup(30 * MS, extrapolate=True).base, only.matrix())


def test_refusals_older_than_buffer_gap_and_empty() -> None:
    buf = PoseBuffer(TrackConfig(capacity=3, max_gap=0.1))
    assert buf.lookup(0).status is Status.NO_ODOMETRY
    for i in range(4):  # capacity 3: the first goes
        buf.add(sample(i * 20 * MS, 0.0, 0.0, 0.0))
    assert len(buf) == 3
    assert buf.lookup(10 * MS).status is Status.TOO_OLD
    buf.add(sample(300 * MS, 0.0, 0.0, 0.0))  # 240 ms after the previous
    gap = buf.lookup(200 * MS)
    assert gap.status is Status.GAP and "gap" in gap.reason
    # Extrapolated across a gap: no velocity, the pose is held.
    assert buf.lookup(310 * MS, extrapolate=True).status is Status.EXTRAPOLATED


def test_out_of_order_duplicate_and_restart() -> None:
    buf = PoseBuffer(TrackConfig(max_backwards=1.0))
    assert buf.add(sample(2 * NS, 0.0, 0.0, 0.0)) is Insert.ADDED
    assert buf.add(sample(2 * NS + 40 * MS, 0.4, 0.0, 0.0)) is Insert.ADDED
    assert buf.add(sample(2 * NS + 20 * MS, 0.2, 0.0, 0.0)) is Insert.REORDERED
    assert buf.add(sample(2 * NS + 20 * MS, 9.0, 0.0, 0.0)) is Insert.DUPLICATE
    # The reordered sample is used where it belongs; the duplicate is not.
    np.testing.assert_allclose(xy_yaw(buf.lookup(2 * NS + 10 * MS).base)[0], 0.1)
    assert buf.add(sample(2 * NS - 500 * MS, 0.0, 0.0, 0.0)) is Insert.TOO_OLD
    assert buf.add(sample(1 * MS, 5.0, 0.0, 0.0)) is Insert.RESTARTED
    assert len(buf) == 1 and buf.newest_ns == 1 * MS


@pytest.mark.parametrize("q", [(0.9, 0.0, 0.0, 0.0), (math.nan, 0.0, 0.0, 1.0),
                               (1.0, 0.0, 0.0, math.inf)])
def test_non_unit_or_nan_quaternions_are_refused(q: tuple[float, ...]) -> None:
    with pytest.raises(ValueError, match="quaternion"):
        PoseSample(0, np.zeros(3), np.array(q))


def test_non_finite_positions_are_refused() -> None:
    with pytest.raises(ValueError, match="position"):
        PoseSample(0, np.array([0.0, math.nan, 0.0]), np.array([1.0, 0.0, 0.0, 0.0]))


def test_odometry_only_map_is_odom_and_camera_uses_the_robot() -> None:
    tracker = PoseTracker(TrackConfig(), DEFAULT_ROBOT, localisation=False)
    tracker.add_odometry(sample(0, 1.0, 2.0, 0.5))
    got = tracker.lookup(0)
    assert got.ok and got.camera is not None
    np.testing.assert_allclose(got.base, base_pose_matrix(1.0, 2.0, 0.5), atol=1e-12)
    np.testing.assert_allclose(got.camera, DEFAULT_ROBOT.camera_from_base(got.base))


def test_extrinsics_camera_behind_the_centre() -> None:
    # A TurtleBot 4-like mount: 6 cm behind the centre, 0.244 m up, level.
    robot = RobotDescription(radius=0.17, height=0.35,
                             camera=CameraMount(x=-0.06, height=0.244))
    tracker = PoseTracker(TrackConfig(), robot, localisation=False)
    tracker.add_odometry(sample(0, 1.0, 0.0, math.pi / 2.0))  # facing +y
    cam = tracker.lookup(0).camera
    assert cam is not None
    # 6 cm behind a base facing +y is 6 cm towards -y; optical z (forward) is +y.
    np.testing.assert_allclose(cam[:3, 3], (1.0, -0.06, 0.244), atol=1e-12)
    np.testing.assert_allclose(cam[:3, 2], (0.0, 1.0, 0.0), atol=1e-12)
    np.testing.assert_allclose(cam[:3, 1], (0.0, 0.0, -1.0), atol=1e-12)  # y down


def test_localiser_correction_composition() -> None:
    tracker = PoseTracker(TrackConfig(), DEFAULT_ROBOT, localisation=True)
    tracker.add_odometry(sample(0, 0.0, 0.0, 0.0))
    tracker.add_odometry(sample(100 * MS, 1.0, 0.0, 0.0))
    assert tracker.lookup(50 * MS).status is Status.NO_LOCALISATION
    # The localiser says the base was at (5, 3) facing +y at 50 ms (odom: (0.5, 0), yaw 0).
    t_fix = base_pose_matrix(5.0, 3.0, math.pi / 2.0)
    fix = PoseSample(50 * MS, t_fix[:3, 3], np.array([math.cos(math.pi / 4), 0.0, 0.0,
                                                      math.sin(math.pi / 4)]))
    assert tracker.add_localisation(fix) == []
    assert tracker.corrections == 1
    np.testing.assert_allclose(tracker.lookup(50 * MS).base, t_fix, atol=1e-12)
    # 0.5 m further along odom x is 0.5 m along map +y.
    np.testing.assert_allclose(xy_yaw(tracker.lookup(100 * MS).base),
                               (5.0, 3.5, math.pi / 2.0), atol=1e-12)
    expected = tracker.map_from_odom
    assert expected is not None
    np.testing.assert_allclose(expected @ base_pose_matrix(0.5, 0.0, 0.0), t_fix, atol=1e-12)
    # An older fix than the one in use is refused.
    assert "not newer" in tracker.add_localisation(sample(40 * MS, 0.0, 0.0, 0.0))[0]


def test_localiser_pose_waits_for_odometry() -> None:
    tracker = PoseTracker(TrackConfig(pending_corrections=2), DEFAULT_ROBOT,
                          localisation=True)
    tracker.add_odometry(sample(0, 0.0, 0.0, 0.0))
    assert tracker.add_localisation(sample(30 * MS, 2.0, 0.0, 0.0)) == []
    assert tracker.pending == 1 and tracker.map_from_odom is None
    tracker.add_odometry(sample(20 * MS, 0.2, 0.0, 0.0))
    assert tracker.pending == 1  # 30 ms is still ahead
    tracker.add_odometry(sample(40 * MS, 0.4, 0.0, 0.0))
    assert tracker.pending == 0
    np.testing.assert_allclose(xy_yaw(tracker.lookup(40 * MS).base), (2.1, 0.0, 0.0),
                               atol=1e-12)
    # A full queue drops its oldest pose, with a reason.
    assert tracker.add_localisation(sample(100 * MS, 0.0, 0.0, 0.0)) == []
    assert tracker.add_localisation(sample(110 * MS, 0.0, 0.0, 0.0)) == []
    refused = tracker.add_localisation(sample(120 * MS, 0.0, 0.0, 0.0))
    assert len(refused) == 1 and "dropped" in refused[0] and tracker.pending == 2


def test_odometry_restart_voids_the_correction() -> None:
    tracker = PoseTracker(TrackConfig(max_backwards=1.0), DEFAULT_ROBOT, localisation=True)
    tracker.add_odometry(sample(5 * NS, 0.0, 0.0, 0.0))
    tracker.add_localisation(sample(5 * NS, 1.0, 1.0, 0.0))
    assert tracker.lookup(5 * NS).ok
    insert, _ = tracker.add_odometry(sample(0, 0.0, 0.0, 0.0))
    assert insert is Insert.RESTARTED
    assert tracker.lookup(0).status is Status.NO_LOCALISATION
    assert tracker.add_localisation(sample(0, 2.0, 0.0, 0.0)) == []
    np.testing.assert_allclose(xy_yaw(tracker.lookup(0).base), (2.0, 0.0, 0.0), atol=1e-12)


def test_config_is_checked() -> None:
    with pytest.raises(ValueError):
        TrackConfig(max_extrapolation=1.0, max_gap=0.5)
    with pytest.raises(ValueError):
        TrackConfig(capacity=1)
