"""Free distance ahead of a base, from one depth image (no ROS).

The robot's forward corridor is the box swept by a forward move: ahead of the base centre,
``|lateral| <= robot_radius + lateral_margin``, between ``floor_margin`` above the floor
(floor returns are not obstacles) and the robot's height, outside the robot's own
footprint disc (the camera may see its chassis). The clearance is the gap between the
robot's front (``x = robot_radius`` in base_link) and the nearest depth point inside that
corridor, ``x - robot_radius``: never more than the true gap, and 0 for points beside the
front half of the robot.

Depth follows REP 118: 32FC1 metres of planar depth; NaN, +inf and 0 are "no return".
-inf means "nearer than the sensor can measure": when ``near_range`` (the sensor's minimum
range) is set, such a pixel counts as an obstacle somewhere on its ray before that range,
at the nearest corridor point of that ray segment (conservative).

What the camera cannot see does not count: with the simulated robot's level camera (0.88 m
up, 63 deg vertical field of view), a low obstacle closer than ~1.4 m is below the image. Pitch the
camera down (``camera_tilt`` < 0) to see near the bumper.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from oval_ros.base.controller import Pose2D
from oval_ros.geometry import CameraIntrinsics, camera_pose_matrix
from oval_ros.robot import DEFAULT_ROBOT, RobotDescription

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class CorridorConfig:
    """Robot and camera geometry (metres, radians; tilt positive looking up); the defaults
    are the simulated robot's (:meth:`from_robot` takes them from a description).

    Args:
        robot_radius: radius of the base footprint (m).
        robot_height: highest point of the robot above the floor (m).
        camera_height: optical centre above the floor (m).
        camera_tilt: camera pitch, positive up (rad).
        camera_x: optical centre ahead of the base centre (m).
        lateral_margin: corridor half-width beyond the robot radius (m).
        floor_margin: points lower than this above the floor are floor (m).
        near_range: sensor minimum range for -inf pixels (m); 0 ignores them.
        stride: use every ``stride``-th pixel row and column.
    """

    robot_radius: float = DEFAULT_ROBOT.radius
    robot_height: float = DEFAULT_ROBOT.height
    camera_height: float = DEFAULT_ROBOT.camera.height
    camera_tilt: float = DEFAULT_ROBOT.camera.tilt
    camera_x: float = DEFAULT_ROBOT.camera.x
    lateral_margin: float = 0.05
    floor_margin: float = 0.05
    near_range: float = 0.0
    stride: int = 4

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not math.isfinite(value):
                raise ValueError(f"{f.name} must be finite, got {value}")
        if self.robot_radius <= 0.0 or self.robot_height <= 0.0 or self.camera_height <= 0.0:
            raise ValueError("robot_radius, robot_height and camera_height must be > 0")
        if self.lateral_margin < 0.0 or self.near_range < 0.0 or self.stride < 1:
            raise ValueError("lateral_margin and near_range must be >= 0, stride >= 1")
        if not 0.0 <= self.floor_margin < self.robot_height:
            raise ValueError("need 0 <= floor_margin < robot_height")
        if abs(self.camera_tilt) >= math.pi / 2.0:
            raise ValueError("camera_tilt must be within (-pi/2, pi/2)")

    @classmethod
    def from_robot(cls, robot: RobotDescription, lateral_margin: float, floor_margin: float,
                   near_range: float, stride: int) -> CorridorConfig:
        """The corridor of ``robot``; its camera must sit on the base's x axis looking ahead
        (the rays are cast from ``camera_x`` only)."""
        if robot.camera.y != 0.0 or robot.camera.yaw != 0.0:
            raise ValueError("the safety corridor needs the camera on the base's x axis "
                             f"looking forward (camera y {robot.camera.y} m, yaw "
                             f"{robot.camera.yaw} rad)")
        return cls(robot_radius=robot.radius, robot_height=robot.height,
                   camera_height=robot.camera.height, camera_tilt=robot.camera.tilt,
                   camera_x=robot.camera.x, lateral_margin=lateral_margin,
                   floor_margin=floor_margin, near_range=near_range, stride=stride)


def camera_rays(
    intrinsics: CameraIntrinsics,
    camera_height: float,
    camera_tilt: float,
    camera_x: float = DEFAULT_ROBOT.camera.x,
    stride: int = 1,
) -> tuple[FloatArray, FloatArray]:
    """Camera origin (3,) and per-pixel ray directions (H', W', 3) in base_link.

    A direction is scaled so that its optical z is 1: ``origin + depth * direction`` is the
    point a planar depth value stands for.
    """
    t = camera_pose_matrix(0.0, 0.0, 0.0, camera_height, camera_tilt)
    u = np.arange(0, intrinsics.width, stride, dtype=np.float64)
    v = np.arange(0, intrinsics.height, stride, dtype=np.float64)
    uu, vv = np.meshgrid(u, v)
    optical = np.stack([(uu - intrinsics.cx) / intrinsics.fx,
                        (vv - intrinsics.cy) / intrinsics.fy, np.ones_like(uu)], axis=-1)
    origin = t[:3, 3] + np.array([camera_x, 0.0, 0.0])
    return origin, optical @ t[:3, :3].T


@lru_cache(maxsize=8)
def _cached_rays(intrinsics: CameraIntrinsics, config: CorridorConfig) -> tuple[
        FloatArray, FloatArray]:
    origin, rays = camera_rays(intrinsics, config.camera_height, config.camera_tilt,
                               config.camera_x, config.stride)
    rays.setflags(write=False)
    return origin, rays


def forward_clearance(
    depth: NDArray[np.floating], intrinsics: CameraIntrinsics, config: CorridorConfig
) -> float:
    """Gap (m) between the robot's front and the nearest depth point in its forward
    corridor; ``inf`` when the corridor holds no return.

    Raises ValueError when the image size does not match the intrinsics.
    """
    if depth.shape != (intrinsics.height, intrinsics.width):
        raise ValueError(f"depth of shape {depth.shape} does not match camera_info "
                         f"{intrinsics.width}x{intrinsics.height}")
    origin, rays = _cached_rays(intrinsics, config)
    s = config.stride
    z = np.asarray(depth[::s, ::s], dtype=np.float64)
    half_width = config.robot_radius + config.lateral_margin
    best = math.inf
    valid = np.isfinite(z) & (z > 0.0)
    if np.any(valid):
        points = origin + z[valid][:, None] * rays[valid]
        inside = ((points[:, 0] > 0.0) & (np.abs(points[:, 1]) <= half_width)
                  & (points[:, 2] >= config.floor_margin)
                  & (points[:, 2] <= config.robot_height)
                  & (np.hypot(points[:, 0], points[:, 1]) >= config.robot_radius))
        if np.any(inside):
            best = float(np.min(points[inside, 0])) - config.robot_radius
    too_near = np.isneginf(z)
    if config.near_range > 0.0 and np.any(too_near):
        best = min(best, _too_near_gap(origin, rays[too_near], config, half_width))
    return max(best, 0.0)


def _too_near_gap(
    origin: FloatArray, rays: FloatArray, config: CorridorConfig, half_width: float
) -> float:
    """Nearest corridor gap along the ray segments from where each ray leaves the robot's
    footprint disc to depth ``near_range`` (slab method)."""
    lo = np.array([0.0, -half_width, config.floor_margin])
    hi = np.array([math.inf, half_width, config.robot_height])
    t_enter = _disc_exit(origin, rays, config.robot_radius)
    t_exit = np.full(rays.shape[0], config.near_range)
    with np.errstate(divide="ignore", invalid="ignore"):
        for axis in range(3):
            d = rays[:, axis]
            a = (lo[axis] - origin[axis]) / d
            b = (hi[axis] - origin[axis]) / d
            inside = bool(lo[axis] <= origin[axis] <= hi[axis])
            parallel = np.abs(d) < 1e-12
            near = np.where(parallel, -np.inf if inside else np.inf, np.fmin(a, b))
            far = np.where(parallel, np.inf if inside else -np.inf, np.fmax(a, b))
            t_enter, t_exit = np.maximum(t_enter, near), np.minimum(t_exit, far)
    hit = t_enter <= t_exit
    if not np.any(hit):
        return math.inf
    x_enter = origin[0] + t_enter[hit] * rays[hit, 0]
    return float(np.min(x_enter)) - config.robot_radius


def _disc_exit(origin: FloatArray, rays: FloatArray, radius: float) -> FloatArray:
    """Ray parameter where each ray leaves the disc |xy| < radius (0 if it starts outside)."""
    ox, oy = float(origin[0]), float(origin[1])
    c = ox * ox + oy * oy - radius * radius
    if c >= 0.0:
        return np.zeros(rays.shape[0])
    a = rays[:, 0] ** 2 + rays[:, 1] ** 2
    b = 2.0 * (ox * rays[:, 0] + oy * rays[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (-b + np.sqrt(b * b - 4.0 * a * c)) / (2.0 * a)
    return np.where(a > 1e-12, t, np.inf)


def propagate_clearance(clearance: float, at_frame: Pose2D, now: Pose2D) -> float:
    """Clearance measured at pose ``at_frame``, carried to pose ``now`` by subtracting the
    distance driven along the frame's heading since (a frame is older than the robot)."""
    driven = ((now.x - at_frame.x) * math.cos(at_frame.yaw)
              + (now.y - at_frame.y) * math.sin(at_frame.yaw))
    return clearance - driven
