"""The one description of the robot every node and both harnesses read (no ROS).

Dimensions, the camera's mounting on ``base_link`` and its default intrinsics, the depth
sensor's range and the base's motion limits are written here once, as the defaults of
:class:`RobotDescription` (the simulated robot). A node declares them as the ``robot.*``
parameters (``oval_ros.node_kit.robot_params``); a real robot overrides them once, for every
node, with a ``/**:`` section of a parameters file (``config/real_robot.yaml``). Settings
that depend on the robot (a planner's inflation, a safety corridor) are derived from it,
plus a margin that is the node's own parameter.

Conventions (REP 103 / 105): ``base_link`` on the floor under the robot's centre, x forward,
y left, z up; the camera's optical frame z forward, x right, y down. Metres and radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from oval_ros.geometry import (
    R_LINK_OPTICAL,
    CameraIntrinsics,
    FloatArray,
    make_transform,
    rot_y,
    rot_z,
)


@dataclass(frozen=True)
class CameraMount:
    """Where the camera's optical centre sits on ``base_link`` and how it is pitched.

    Args:
        x: ahead of the base centre (m; negative behind).
        y: left of the base centre (m).
        height: above the floor (m).
        tilt: pitch at rest, positive looking up (rad).
        yaw: heading relative to the base's x axis (rad; 0 looks forward).
    """

    x: float = 0.0
    y: float = 0.0
    height: float = 0.88
    tilt: float = 0.0
    yaw: float = 0.0

    def __post_init__(self) -> None:
        _finite(self)
        if self.height <= 0.0:
            raise ValueError(f"camera height {self.height} m must be > 0")
        if abs(self.tilt) >= math.pi / 2.0:
            raise ValueError("camera tilt must be within (-pi/2, pi/2)")

    def base_to_optical(self, tilt: float | None = None) -> FloatArray:
        """``T_base_optical``: optical-frame coordinates to ``base_link`` (4x4). ``tilt``
        replaces the resting pitch (a pan-tilt head that moved)."""
        pitch = self.tilt if tilt is None else tilt
        rotation = rot_z(self.yaw) @ rot_y(-pitch) @ R_LINK_OPTICAL
        return make_transform(rotation, np.array([self.x, self.y, self.height]))


@dataclass(frozen=True)
class DepthCamera:
    """The RGB-D camera's default image and range (``camera_info`` overrides the image).

    Args:
        width: image width (px).
        height: image height (px).
        hfov: horizontal field of view (rad).
        depth_min: nearest valid depth (m); nearer is -inf (REP 118).
        depth_max: farthest valid depth (m); farther is +inf (REP 118).
    """

    width: int = 320
    height: int = 240
    hfov: float = math.radians(79.0)
    depth_min: float = 0.5
    depth_max: float = 5.0

    def __post_init__(self) -> None:
        _finite(self)
        if self.width < 1 or self.height < 1:
            raise ValueError("image size must be at least 1x1 px")
        if not 0.0 < self.hfov < math.pi:
            raise ValueError("hfov must be within (0, pi)")
        if not 0.0 <= self.depth_min < self.depth_max:
            raise ValueError("need 0 <= depth_min < depth_max")

    def intrinsics(self) -> CameraIntrinsics:
        """Square pixels, principal point at the image centre."""
        return CameraIntrinsics.from_hfov(self.width, self.height, self.hfov)


@dataclass(frozen=True)
class MotionLimits:
    """What the base may be commanded (m/s, rad/s, m/s^2, rad/s^2)."""

    max_linear_speed: float = 0.3
    max_angular_speed: float = 1.0
    linear_accel: float = 0.5
    angular_accel: float = 2.0

    def __post_init__(self) -> None:
        _finite(self)
        if min(self.max_linear_speed, self.max_angular_speed, self.linear_accel,
               self.angular_accel) <= 0.0:
            raise ValueError("motion limits must be > 0")


@dataclass(frozen=True)
class RobotDescription:
    """A mobile base with one RGB-D camera. Defaults: the simulated robot of ``sim_bridge``.

    Args:
        radius: footprint radius (m): the base fits in a cylinder this wide.
        height: highest point above the floor (m).
        camera: mounting of the camera on ``base_link``.
        sensor: the camera's default image and depth range.
        limits: the base's motion limits.
    """

    radius: float = 0.18
    height: float = 1.2
    camera: CameraMount = field(default_factory=CameraMount)
    sensor: DepthCamera = field(default_factory=DepthCamera)
    limits: MotionLimits = field(default_factory=MotionLimits)

    def __post_init__(self) -> None:
        _finite(self)
        if self.radius <= 0.0 or self.height <= 0.0:
            raise ValueError("radius and height must be > 0")
        if self.camera.height > self.height + 1e-9:
            raise ValueError(f"camera at {self.camera.height} m above a {self.height} m "
                             "robot")

    def base_from_camera(self, t_map_optical: FloatArray, tilt: float | None = None
                         ) -> FloatArray:
        """``T_map_base`` from the camera's pose: where the base centre is, on the floor,
        when the optical frame is at ``t_map_optical`` (``tilt``: the head's current pitch)."""
        t_map_base = t_map_optical @ np.linalg.inv(self.camera.base_to_optical(tilt))
        # The base stands level: keep its heading and position, drop roll and pitch.
        level = make_transform(rot_z(math.atan2(t_map_base[1, 0], t_map_base[0, 0])),
                               t_map_base[:3, 3].copy())
        return level

    def base_on_floor(self, x: float, y: float, heading: float) -> tuple[float, float, float]:
        """The base's ``(x, y, yaw)`` when the camera's optical centre is at ``(x, y)`` and
        its optical axis heads ``heading`` (map frame, rad): :meth:`base_from_camera` in the
        plane, for any tilt (the head pitches about the optical centre, which moves neither).
        Nothing is added for a camera on the base's axis looking ahead (bit-exact)."""
        yaw = heading - self.camera.yaw
        if yaw > math.pi:  # back into [-pi, pi], where atan2 puts headings
            yaw -= 2.0 * math.pi
        elif yaw < -math.pi:
            yaw += 2.0 * math.pi
        c, s = math.cos(yaw), math.sin(yaw)
        cam = self.camera
        return (x - (c * cam.x - s * cam.y), y - (s * cam.x + c * cam.y), yaw)

    def camera_from_base(self, t_map_base: FloatArray, tilt: float | None = None
                         ) -> FloatArray:
        """``T_map_optical`` of the camera on a base at ``t_map_base``."""
        return t_map_base @ self.camera.base_to_optical(tilt)


def _finite(obj: object) -> None:
    """Every float field of a dataclass is finite."""
    for f in fields(obj):  # type: ignore[arg-type]
        value = getattr(obj, f.name)
        if isinstance(value, float) and not math.isfinite(value):
            raise ValueError(f"{type(obj).__name__}.{f.name} must be finite, got {value}")


# The simulated robot: what every default in the package is derived from.
DEFAULT_ROBOT = RobotDescription()
