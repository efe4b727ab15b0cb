"""A simulated imperfect base and depth camera for tests and benchmarks (no ROS).

Not used by any node: :class:`DiffDriveModel` stands in for a real driver when the base
controller is exercised in-process, and :func:`render_depth` draws the planar depth image a
pinhole camera on that base sees of a floor and box obstacles.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from oval_ros.base.clearance import camera_rays
from oval_ros.base.controller import Pose2D
from oval_ros.geometry import CameraIntrinsics, wrap_angle
from oval_ros.robot import DEFAULT_ROBOT


@dataclass(frozen=True)
class DiffDriveConfig:
    """How far the model departs from an ideal base.

    Args:
        latency_ticks: a command takes effect this many ``step`` calls after it is sent.
        time_constant: first-order lag of the achieved velocity behind the command (s).
        velocity_noise: relative standard deviation of the achieved velocity per step (slip).
        scale_error_std: standard deviation of a per-model constant velocity scale error
            (wheel radius / track width miscalibration), drawn once from the seed.
        curvature_std: standard deviation of a per-model curvature bias (rad/m): unequal
            wheels make a straight command drive an arc, which the heading hold must fight.
    """

    latency_ticks: int = 2
    time_constant: float = 0.1
    velocity_noise: float = 0.05
    scale_error_std: float = 0.03
    curvature_std: float = 0.1

    def __post_init__(self) -> None:
        if self.latency_ticks < 0:
            raise ValueError("latency_ticks must be >= 0")
        for name in ("time_constant", "velocity_noise", "scale_error_std", "curvature_std"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {value}")


class DiffDriveModel:
    """A unicycle base with command latency, velocity lag and seeded noise.

    ``pose`` is both the true pose and the odometry (a driver integrating the wheels it
    really turned); the controller closes its loop on it.
    """

    def __init__(
        self,
        config: DiffDriveConfig | None = None,
        pose: Pose2D | None = None,
        seed: int = 0,
    ) -> None:
        self.config = config or DiffDriveConfig()
        self._rng = np.random.default_rng(seed)
        self.pose = pose or Pose2D(0.0, 0.0, 0.0)
        self.vx = 0.0
        self.wz = 0.0
        self._scale = 1.0 + self.config.scale_error_std * self._rng.standard_normal(2)
        self._curvature = self.config.curvature_std * float(self._rng.standard_normal())
        self._queue: deque[tuple[float, float]] = deque(
            [(0.0, 0.0)] * self.config.latency_ticks)
        self.travelled = 0.0

    def step(self, vx: float, wz: float, dt: float) -> Pose2D:
        """Send a command, advance ``dt`` seconds, and return the new pose."""
        self._queue.append((vx, wz))
        cmd_vx, cmd_wz = self._queue.popleft()
        tau = self.config.time_constant
        alpha = 1.0 if tau == 0.0 else 1.0 - math.exp(-dt / tau)
        self.vx += (cmd_vx * self._scale[0] - self.vx) * alpha
        self.wz += (cmd_wz * self._scale[1] - self.wz) * alpha
        noise = 1.0 + self.config.velocity_noise * self._rng.standard_normal(2)
        v = self.vx * noise[0]
        w = self.wz * noise[1] + self._curvature * v
        # Exact arc integration (midpoint heading), exact for constant v, w over dt.
        p = self.pose
        mid = p.yaw + 0.5 * w * dt
        chord = v * dt if abs(w * dt) < 1e-9 else 2.0 * v / w * math.sin(0.5 * w * dt)
        self.pose = Pose2D(p.x + chord * math.cos(mid), p.y + chord * math.sin(mid),
                           wrap_angle(p.yaw + w * dt))
        self.travelled += abs(v) * dt
        return self.pose


@dataclass(frozen=True)
class Box:
    """An axis-aligned box in the base frame (x forward, y left, z up; metres)."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]


def render_depth(
    intrinsics: CameraIntrinsics,
    camera_height: float,
    camera_tilt: float,
    boxes: list[Box],
    floor: bool = True,
    camera_x: float = DEFAULT_ROBOT.camera.x,
    max_range: float = math.inf,
) -> NDArray[np.float32]:
    """Planar depth (32FC1 metres, NaN = no return) of a floor at z = 0 and ``boxes``.

    The camera sits ``camera_x`` ahead of the base centre at ``camera_height``, pitched by
    ``camera_tilt`` (rad, positive up). Returns beyond ``max_range`` are NaN.
    """
    origin, directions = camera_rays(intrinsics, camera_height, camera_tilt, camera_x)
    d = directions.reshape(-1, 3)
    # Ray parameter t is the planar depth: directions have optical z = 1.
    best = np.full(d.shape[0], np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        if floor:
            t_floor = np.where(d[:, 2] < 0.0, -origin[2] / d[:, 2], np.inf)
            best = np.minimum(best, t_floor)
        for box in boxes:
            t_lo = np.zeros(d.shape[0])
            t_hi = np.full(d.shape[0], np.inf)
            for axis in range(3):
                o, di = origin[axis], d[:, axis]
                a = (box.lo[axis] - o) / di
                b = (box.hi[axis] - o) / di
                inside = (box.lo[axis] <= o) & (o <= box.hi[axis])
                near = np.where(di == 0.0, np.where(inside, -np.inf, np.inf), np.minimum(a, b))
                far = np.where(di == 0.0, np.where(inside, np.inf, -np.inf), np.maximum(a, b))
                t_lo, t_hi = np.maximum(t_lo, near), np.minimum(t_hi, far)
            hit = (t_lo <= t_hi) & (t_hi > 0.0)
            best = np.minimum(best, np.where(hit, t_lo, np.inf))
    best[best > max_range] = np.inf
    depth = best.reshape(intrinsics.height, intrinsics.width).astype(np.float32)
    depth[~np.isfinite(depth)] = np.nan
    return depth
