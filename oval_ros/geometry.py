"""Frames, camera model and 4x4 transforms shared by every core module (no ROS).

Conventions (REP 103 / REP 105):
- ``map``: x, y on the ground plane, z up, metres; yaw counter-clockwise from +x.
- ``base_link``: x forward, y left, z up, on the floor under the robot centre.
- camera optical frame: z forward, x right, y down; pixel (u, v) = (column, row).
- A transform ``T_a_b`` is a 4x4 matrix that maps coordinates in frame b to frame a.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

# Rotation taking optical-frame coordinates to a REP-103 body frame (x fwd, y left, z up).
R_LINK_OPTICAL: FloatArray = np.array(
    [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]
)


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics of an image of ``width`` x ``height`` pixels (K of camera_info)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def from_hfov(cls, width: int, height: int, hfov: float) -> CameraIntrinsics:
        """Square pixels, principal point at the image centre, horizontal FOV in radians."""
        f = (width / 2.0) / math.tan(hfov / 2.0)
        return cls(width, height, f, f, width / 2.0, height / 2.0)

    @property
    def hfov(self) -> float:
        """Horizontal field of view in radians."""
        return 2.0 * math.atan2(self.width / 2.0, self.fx)

    def k_matrix(self) -> FloatArray:
        """The 3x3 camera matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


def rot_z(yaw: float) -> FloatArray:
    """3x3 rotation about +z by ``yaw`` radians."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_y(angle: float) -> FloatArray:
    """3x3 rotation about +y by ``angle`` radians."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def make_transform(rotation: FloatArray, translation: FloatArray) -> FloatArray:
    """4x4 homogeneous transform from a 3x3 rotation and a 3-vector."""
    t = np.eye(4)
    t[:3, :3] = rotation
    t[:3, 3] = translation
    return t


def base_pose_matrix(x: float, y: float, yaw: float, z: float = 0.0) -> FloatArray:
    """``T_map_base``: the robot's base_link in the map frame."""
    return make_transform(rot_z(yaw), np.array([x, y, z]))


def camera_pose_matrix(
    x: float, y: float, yaw: float, camera_height: float, tilt: float, floor_z: float = 0.0
) -> FloatArray:
    """``T_map_optical`` for a camera at ``camera_height`` above base_link.

    ``tilt`` is the camera pitch in radians, positive looking up.
    """
    r_link = rot_z(yaw) @ rot_y(-tilt)
    return make_transform(r_link @ R_LINK_OPTICAL, np.array([x, y, floor_z + camera_height]))


def transform_points(t: FloatArray, points: FloatArray) -> FloatArray:
    """Apply a 4x4 transform to an (N, 3) array of points."""
    return points @ t[:3, :3].T + t[:3, 3]


def yaw_of(t: FloatArray) -> float:
    """Heading of a transform's body x axis projected on the ground plane."""
    return math.atan2(t[1, 0], t[0, 0])


def wrap_angle(angle: float) -> float:
    """Angle wrapped into [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def backproject_pixels(
    u: FloatArray, v: FloatArray, z: FloatArray, intrinsics: CameraIntrinsics
) -> FloatArray:
    """Pixels (u, v) with planar depth z (metres) → (N, 3) points in the optical frame."""
    x = (u - intrinsics.cx) * z / intrinsics.fx
    y = (v - intrinsics.cy) * z / intrinsics.fy
    return np.stack([x, y, z], axis=-1)


def backproject_depth(
    depth: NDArray[np.float32],
    intrinsics: CameraIntrinsics,
    min_range: float,
    max_range: float,
    stride: int = 1,
) -> FloatArray:
    """Depth image (32FC1 metres, planar z) → (N, 3) optical-frame points.

    Pixels that are NaN, inf, or outside [min_range, max_range] are dropped; ``stride``
    subsamples rows and columns for speed.
    """
    d = depth[::stride, ::stride]
    # float64 bounds: a float32 image is compared exactly, without a float64 copy of it.
    keep = (d >= np.float64(min_range)) & (d <= np.float64(max_range))  # NaN, inf fail
    ray_x, ray_y = ray_table(intrinsics, stride)
    z = d[keep].astype(np.float64)
    return np.stack([ray_x[keep] * z, ray_y[keep] * z, z], axis=-1)


@lru_cache(maxsize=8)
def ray_table(intrinsics: CameraIntrinsics, stride: int = 1) -> tuple[FloatArray, FloatArray]:
    """Per-pixel (x / z, y / z) of the optical-frame rays of every ``stride``-th row and
    column: a point at planar depth z is (x/z * z, y/z * z, z). Cached per intrinsics and
    stride (read-only arrays), so a frame pays for multiplications only."""
    if stride < 1:
        raise ValueError(f"stride must be >= 1, got {stride}")
    u = np.arange(0, intrinsics.width, stride, dtype=np.float64)
    v = np.arange(0, intrinsics.height, stride, dtype=np.float64)
    ray_x = np.broadcast_to((u - intrinsics.cx) / intrinsics.fx, (v.size, u.size)).copy()
    ray_y = np.broadcast_to(((v - intrinsics.cy) / intrinsics.fy)[:, None],
                            (v.size, u.size)).copy()
    ray_x.flags.writeable = False
    ray_y.flags.writeable = False
    return ray_x, ray_y
