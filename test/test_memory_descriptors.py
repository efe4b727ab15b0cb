"""Descriptors X, H, C and Sim against hand-computed numbers (no ROS)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from oval_ros.geometry import CameraIntrinsics, camera_pose_matrix
from oval_ros.memory.descriptors import (
    GeometryConfig,
    confidence,
    depth_at_box_centre,
    histogram_intersection,
    hsv_histogram,
    object_geometry,
    object_position,
)

K = CameraIntrinsics(640, 480, 400.0, 400.0, 320.0, 240.0)
BOX = (410, 230, 430, 250)  # centre pixel (419.5, 239.5)


def test_confidence_hand_computed() -> None:
    # centre (149.5, 99.5), image centre (319.5, 239.5): offset sqrt(170² + 140²) = 220.227;
    # exponent 10 · 220.227 · 2 / 10000 = 0.440454.
    c = confidence((100, 50, 200, 150), 2.0, (640, 480), sigma=10.0)
    assert c == pytest.approx(0.643744, rel=1e-5)
    assert c == pytest.approx(math.exp(-10.0 * math.sqrt(48500.0) * 2.0 / 10000.0))


def test_confidence_is_one_for_a_centred_box_and_falls_with_depth() -> None:
    assert confidence((0, 0, 640, 480), 5.0, (640, 480), 10.0) == 1.0
    near = confidence((400, 200, 450, 250), 1.0, (640, 480), 10.0)
    far = confidence((400, 200, 450, 250), 4.0, (640, 480), 10.0)
    assert far == pytest.approx(near**4)


def test_confidence_refuses_zero_area() -> None:
    with pytest.raises(ValueError):
        confidence((5, 5, 5, 9), 1.0, (640, 480), 10.0)


def test_object_position_through_depth_optical_and_map() -> None:
    depth = np.full((480, 640), 2.0, np.float32)
    x_opt = object_position(depth, BOX, K, np.eye(4))
    assert x_opt is not None
    # x = (419.5 − 320) · 2 / 400, y = (239.5 − 240) · 2 / 400, z = 2
    np.testing.assert_allclose(x_opt, [0.4975, -0.0025, 2.0])
    # Camera at (1, 2), 1 m high, facing +x: optical z → +x, x → −y, y → −z.
    t = camera_pose_matrix(1.0, 2.0, 0.0, 1.0, 0.0)
    x_map = object_position(depth, BOX, K, t)
    assert x_map is not None
    np.testing.assert_allclose(x_map, [3.0, 1.5025, 1.0025], atol=1e-12)


def test_depth_hole_at_centre_uses_the_window_median() -> None:
    depth = np.full((480, 640), 9.0, np.float32)
    depth[238:243, 418:423] = [[1.0, 2.0, 3.0, 4.0, 5.0]] * 5
    depth[240, 420] = np.nan  # the centre pixel (419.5, 239.5) rounds to (420, 240)
    assert depth_at_box_centre(depth, BOX) == 3.0
    depth[240, 420] = np.inf
    assert depth_at_box_centre(depth, BOX) == 3.0
    depth[240, 420] = 7.0
    assert depth_at_box_centre(depth, BOX) == 7.0


def test_depth_falls_back_to_the_inner_box_then_none() -> None:
    depth = np.full((480, 640), np.nan, np.float32)
    depth[236, 414:426] = 3.0  # inside the inner half (415..425 × 235..245), off the window
    depth[230, :] = 8.0  # box edge row, outside the inner region
    assert depth_at_box_centre(depth, BOX) == 3.0
    depth[236, :] = 0.0  # zero is no depth either
    assert depth_at_box_centre(depth, BOX) is None
    assert object_position(depth, BOX, K, np.eye(4)) is None


def test_hsv_histogram_bins_and_sum() -> None:
    rgb = np.zeros((10, 20, 3), np.uint8)
    rgb[:, :10] = (255, 0, 0)  # red: h 0, s 255, v 255
    rgb[:, 10:] = (0, 0, 255)  # blue: OpenCV hue 120 → bin 120 / 22.5 = 5
    h = hsv_histogram(rgb, (8, 8, 4))
    assert h.shape == (8, 8, 4)
    assert float(h.sum()) == pytest.approx(1.0)
    assert h[0, 7, 3] == pytest.approx(0.5)
    assert h[5, 7, 3] == pytest.approx(0.5)


def test_histogram_intersection_hand_computed() -> None:
    a = np.array([0.5, 0.5, 0.0])
    b = np.array([0.2, 0.3, 0.5])
    assert histogram_intersection(a, b) == pytest.approx(0.5)
    assert histogram_intersection(b, b) == pytest.approx(1.0)
    assert histogram_intersection(a, np.array([0.0, 0.0, 1.0])) == 0.0


def frame_object(near: float, far: float, bar: int) -> tuple[np.ndarray, tuple[int, ...]]:
    """A wall at ``far`` and, in front of it at ``near``, a square outline ``bar`` px thick
    (a chair seen through its back, a table under its top): the box centre sees the wall."""
    depth = np.full((K.height, K.width), far, np.float32)
    box = (290, 210, 350, 270)
    x0, y0, x1, y1 = box
    depth[y0:y1, x0:x1] = near
    depth[y0 + bar:y1 - bar, x0 + bar:x1 - bar] = far
    return depth, box


def test_geometry_takes_the_object_where_the_box_centre_sees_past_it() -> None:
    depth, box = frame_object(2.0, 3.5, 12)
    centre = float(depth[240, 320])
    assert centre == pytest.approx(3.5)
    geometry = object_geometry(depth, box, K, np.eye(4), centre, GeometryConfig())
    assert geometry is not None
    assert geometry.position[2] == pytest.approx(2.0, abs=0.01)  # not on the wall
    assert geometry.extent < 0.5  # the 0.3 m outline, not the wall behind it


def test_geometry_keeps_the_centre_depth_on_a_solid_object() -> None:
    depth, box = frame_object(2.0, 3.5, 30)  # solid: the centre is on the object
    geometry = object_geometry(depth, box, K, np.eye(4), 2.0, GeometryConfig())
    assert geometry is not None
    assert geometry.position[2] == pytest.approx(2.0, abs=0.01)
    # A few near pixels (less than near_pct of the box) do not pull it off the wall.
    depth, box = frame_object(2.0, 3.5, 2)
    geometry = object_geometry(depth, box, K, np.eye(4), 3.5, GeometryConfig())
    assert geometry is not None
    assert geometry.position[2] == pytest.approx(3.5, abs=0.01)
