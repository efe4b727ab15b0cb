"""Kinematic robot with an RGB-D + segmentation camera in a pybullet World (no ROS).

Depth is planar z-depth in metres with REP 118 codes (+inf beyond ``depth_max``, -inf
nearer than ``depth_min``); segmentation holds instance ids (>= 1) or the SEG_* codes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from oval_ros.actions import FORWARD_STEP_M, TILT_ANGLE_RAD, TURN_ANGLE_RAD, Action
from oval_ros.geometry import CameraIntrinsics, camera_pose_matrix, wrap_angle
from oval_ros.robot import DEFAULT_ROBOT, RobotDescription
from sim_bridge.scene import Scene, SceneConfig, build_scene
from sim_bridge.world import World

# optical frame (x right, y down, z forward) -> OpenGL camera frame (y up, looking along -z)
_OPTICAL_TO_GL = np.diag([1.0, -1.0, -1.0, 1.0])
# TinyRenderer drops triangles with a vertex exactly in the camera plane (w = 0), which
# happens whenever the robot stands on a room boundary facing along an axis; rendering from
# this far behind the published eye avoids it, and the depth is corrected by the same amount.
_EYE_BACKOFF_M = 1.7e-5
_RENDER_OFFSET = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0],
                           [0.0, 0.0, 1.0, -_EYE_BACKOFF_M], [0.0, 0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class SimConfig:
    """Camera and robot parameters (metres, degrees); the defaults are the simulated robot's
    (:data:`oval_ros.robot.DEFAULT_ROBOT`), :meth:`for_robot` takes another description.
    The simulated camera sits on the base's vertical axis looking ahead."""

    width: int = DEFAULT_ROBOT.sensor.width
    height: int = DEFAULT_ROBOT.sensor.height
    hfov_deg: float = math.degrees(DEFAULT_ROBOT.sensor.hfov)
    camera_height: float = DEFAULT_ROBOT.camera.height
    depth_min: float = DEFAULT_ROBOT.sensor.depth_min
    depth_max: float = DEFAULT_ROBOT.sensor.depth_max
    robot_radius: float = DEFAULT_ROBOT.radius
    robot_height: float = DEFAULT_ROBOT.height
    ground_clearance: float = 0.02
    tilt_min_deg: float = -60.0
    tilt_max_deg: float = 30.0
    near: float = 0.1
    far: float = 20.0
    forward_step: float = FORWARD_STEP_M
    turn_angle: float = TURN_ANGLE_RAD
    tilt_angle: float = TILT_ANGLE_RAD
    collision_substeps: int = 2

    def __post_init__(self) -> None:
        if not (32 <= self.width <= 1920 and 24 <= self.height <= 1080):
            raise ValueError(
                f"resolution {self.width}x{self.height} outside 32..1920 x 24..1080"
            )
        if not 1.0 <= self.hfov_deg <= 170.0:
            raise ValueError(f"hfov_deg {self.hfov_deg} outside 1..170")
        if not 0.0 < self.near < self.far:
            raise ValueError(f"need 0 < near < far, got near={self.near} far={self.far}")
        if not 0.0 <= self.depth_min < self.depth_max:
            raise ValueError("need 0 <= depth_min < depth_max")
        if not self.tilt_min_deg <= 0.0 <= self.tilt_max_deg:
            raise ValueError("need tilt_min_deg <= 0 <= tilt_max_deg")
        if not 0.0 < self.camera_height < self.robot_height:
            raise ValueError("the camera must sit inside the robot (0 < height < robot)")
        if self.robot_radius <= 0.0 or self.collision_substeps < 1:
            raise ValueError("robot_radius must be > 0 and collision_substeps >= 1")

    @classmethod
    def for_robot(cls, robot: RobotDescription, width: int, height: int) -> SimConfig:
        """The simulator of ``robot``, rendering ``width`` x ``height`` images. Refused for a
        camera the simulator cannot place: off the base's axis, turned or pitched at rest."""
        cam = robot.camera
        if cam.x != 0.0 or cam.y != 0.0 or cam.yaw != 0.0 or cam.tilt != 0.0:
            raise ValueError("the simulator models a level camera on the base's vertical "
                             f"axis looking ahead, not {cam}")
        return cls(width=width, height=height, hfov_deg=math.degrees(robot.sensor.hfov),
                   camera_height=cam.height, depth_min=robot.sensor.depth_min,
                   depth_max=robot.sensor.depth_max, robot_radius=robot.radius,
                   robot_height=robot.height)


@dataclass(frozen=True)
class Pose:
    """Robot pose: map-frame position, heading, camera tilt (positive up), level."""

    x: float
    y: float
    yaw: float
    tilt: float
    floor: int


@dataclass(frozen=True)
class StepResult:
    """Outcome of one action."""

    collided: bool


@dataclass(frozen=True)
class Observation:
    """One camera frame and the pose it was taken from."""

    rgb: NDArray[np.uint8]
    depth: NDArray[np.float32]
    seg: NDArray[np.int32]
    intrinsics: CameraIntrinsics
    T_map_optical: NDArray[np.float64]
    pose: Pose


class Simulator:
    """Discrete-action robot in a World, rendered by pybullet's TinyRenderer; ``move`` is the
    continuous motion a velocity-driven base (sim_bridge.drive) integrates."""

    def __init__(self, world: World, config: SimConfig | None = None) -> None:
        self.world = world
        self.config = cfg = config or SimConfig()
        self.scene: Scene = build_scene(world, SceneConfig(
            robot_radius=cfg.robot_radius, robot_height=cfg.robot_height,
            ground_clearance=cfg.ground_clearance))
        hfov = math.radians(cfg.hfov_deg)
        f = (cfg.width / 2.0) / math.tan(hfov / 2.0)
        # TinyRenderer: pixel (c, r) samples image coordinate (c, r + 1) -> cy = h/2 - 1
        self.intrinsics = CameraIntrinsics(cfg.width, cfg.height, f, f, cfg.width / 2.0,
                                           cfg.height / 2.0 - 1.0)
        vfov = 2.0 * math.degrees(math.atan((cfg.height / 2.0) / f))
        self._projection = p.computeProjectionMatrixFOV(
            vfov, cfg.width / cfg.height, cfg.near, cfg.far, physicsClientId=self.scene.client)
        self._pose: Pose | None = None
        self._path = 0.0
        self._floor_z = {f.index: f.z for f in world.floors}

    # -- lifecycle ------------------------------------------------------------------
    def close(self) -> None:
        """Release the pybullet client."""
        self.scene.close()

    def __enter__(self) -> Simulator:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    # -- state ----------------------------------------------------------------------
    @property
    def pose(self) -> Pose:
        """Current pose (RuntimeError before reset)."""
        if self._pose is None:
            raise RuntimeError("Simulator.reset() has not been called")
        return self._pose

    @property
    def path_length(self) -> float:
        """Metres travelled since the last reset."""
        return self._path

    def reset(self, x: float, y: float, yaw: float, floor: int = 0, tilt: float = 0.0) -> None:
        """Place the robot; a pose outside the world or in collision is refused unchanged."""
        if floor not in self._floor_z:
            raise ValueError(f"world has no floor {floor}")
        if not all(math.isfinite(v) for v in (x, y, yaw, tilt)):
            raise ValueError("pose values must be finite")
        if self.world.room_at(x, y, floor) is None:
            raise ValueError(f"({x:.3f}, {y:.3f}) on floor {floor} is outside every room")
        lo, hi = math.radians(self.config.tilt_min_deg), math.radians(self.config.tilt_max_deg)
        if not lo - 1e-9 <= tilt <= hi + 1e-9:
            raise ValueError(f"tilt {tilt:.3f} rad outside [{lo:.3f}, {hi:.3f}]")
        if self.collision_check(x, y, floor):
            raise ValueError(f"({x:.3f}, {y:.3f}) on floor {floor} is in collision")
        self._pose = Pose(float(x), float(y), wrap_angle(float(yaw)), float(tilt), floor)
        self._path = 0.0

    def step(self, action: Action | int) -> StepResult:
        """Apply one discrete action; a blocked MOVE_FORWARD leaves the robot in place."""
        pose = self.pose
        try:
            act = Action(int(action))
        except ValueError:
            raise ValueError(f"unknown action code {action!r}") from None
        cfg = self.config
        if act == Action.MOVE_FORWARD:
            dx = cfg.forward_step * math.cos(pose.yaw)
            dy = cfg.forward_step * math.sin(pose.yaw)
            if self.first_blocked(pose.x, pose.y, dx, dy, pose.floor,
                                  cfg.collision_substeps) is not None:
                return StepResult(collided=True)
            self._pose = Pose(pose.x + dx, pose.y + dy, pose.yaw, pose.tilt, pose.floor)
            self._path += cfg.forward_step
        elif act in (Action.TURN_LEFT, Action.TURN_RIGHT):
            sign = 1.0 if act == Action.TURN_LEFT else -1.0
            yaw = wrap_angle(pose.yaw + sign * cfg.turn_angle)
            self._pose = Pose(pose.x, pose.y, yaw, pose.tilt, pose.floor)
        elif act in (Action.LOOK_UP, Action.LOOK_DOWN):
            sign = 1.0 if act == Action.LOOK_UP else -1.0
            tilt = min(max(pose.tilt + sign * cfg.tilt_angle, math.radians(cfg.tilt_min_deg)),
                       math.radians(cfg.tilt_max_deg))
            self._pose = Pose(pose.x, pose.y, pose.yaw, tilt, pose.floor)
        return StepResult(collided=False)

    def move(self, dx: float, dy: float, dyaw: float) -> float:
        """Continuous motion (cmd_vel mode): translate by (dx, dy) metres in the map frame
        along a straight line, up to its last collision-free check point, then turn by
        ``dyaw``; returns the fraction of the translation done (1.0 = unobstructed).

        Check points are spaced at most ``forward_step / collision_substeps`` apart, the
        stepped mode's resolution. The robot is a vertical cylinder, so turning in place
        never collides.
        """
        pose = self.pose
        if not all(math.isfinite(v) for v in (dx, dy, dyaw)):
            raise ValueError("motion must be finite")
        cfg = self.config
        fraction = 1.0
        distance = math.hypot(dx, dy)
        if distance > 0.0:
            n = max(1, math.ceil(distance / (cfg.forward_step / cfg.collision_substeps)))
            k = self.first_blocked(pose.x, pose.y, dx, dy, pose.floor, n)
            fraction = 1.0 if k is None else (k - 1) / n
        self._pose = Pose(pose.x + dx * fraction, pose.y + dy * fraction,
                          wrap_angle(pose.yaw + dyaw), pose.tilt, pose.floor)
        self._path += distance * fraction
        return fraction

    # -- sensing --------------------------------------------------------------------
    def camera_pose(self) -> NDArray[np.float64]:
        """``T_map_optical`` of the current pose."""
        pose = self.pose
        return camera_pose_matrix(pose.x, pose.y, pose.yaw, self.config.camera_height,
                                  pose.tilt, self._floor_z[pose.floor])

    def camera_matrices(self) -> tuple[list[float], tuple[float, ...]]:
        """(view, projection) matrices for ``p.getCameraImage`` at the current pose."""
        return self._view(self.camera_pose()), self._projection

    @staticmethod
    def _view(t_map_optical: NDArray[np.float64]) -> list[float]:
        view = np.linalg.inv(t_map_optical @ _RENDER_OFFSET @ _OPTICAL_TO_GL)
        return view.flatten(order="F").tolist()

    def observe(self) -> Observation:
        """Render RGB, metric depth and instance segmentation at the current pose."""
        pose = self.pose
        cfg = self.config
        t_map_optical = self.camera_pose()
        _, _, rgba, buf, raw = p.getCameraImage(
            cfg.width, cfg.height, self._view(t_map_optical), self._projection, shadow=0,
            renderer=p.ER_TINY_RENDERER, physicsClientId=self.scene.client)
        rgb = np.ascontiguousarray(np.reshape(rgba, (cfg.height, cfg.width, 4))[:, :, :3],
                                   dtype=np.uint8)
        d = np.reshape(buf, (cfg.height, cfg.width)).astype(np.float64)
        z = (cfg.far * cfg.near / (cfg.far - (cfg.far - cfg.near) * d)
             - _EYE_BACKOFF_M).astype(np.float32)
        z[z > cfg.depth_max] = np.inf
        z[z < cfg.depth_min] = -np.inf
        seg = self.scene.seg_lut[np.reshape(raw, (cfg.height, cfg.width)) + 1]
        return Observation(rgb, z, seg, self.intrinsics, t_map_optical, pose)

    # -- collision ------------------------------------------------------------------
    def first_blocked(
        self, x: float, y: float, dx: float, dy: float, floor: int, substeps: int
    ) -> int | None:
        """The collision model of both modes: of ``substeps`` equally spaced points on the
        straight move (x, y) -> (x + dx, y + dy), the first (1-based) where the robot would
        leave every room or touch a wall or object; None when the whole move is free."""
        for k in range(1, substeps + 1):
            px, py = x + dx * k / substeps, y + dy * k / substeps
            if self.world.room_at(px, py, floor) is None or self.collision_check(px, py, floor):
                return k
        return None

    def collision_check(self, x: float, y: float, floor: int) -> bool:
        """Whether the robot cylinder at (x, y) on ``floor`` touches a wall or object."""
        cfg = self.config
        client, robot = self.scene.client, self.scene.robot
        z0 = self._floor_z[floor] + cfg.ground_clearance
        p.resetBasePositionAndOrientation(robot, [x, y, z0 + cfg.robot_height / 2],
                                          [0.0, 0.0, 0.0, 1.0], physicsClientId=client)
        r = cfg.robot_radius
        hits = p.getOverlappingObjects([x - r, y - r, z0], [x + r, y + r, z0 + cfg.robot_height],
                                       physicsClientId=client)
        for uid, link in hits or ():
            if uid in self.scene.obstacles and p.getClosestPoints(
                    robot, uid, 0.0, linkIndexB=link, physicsClientId=client):
                return True
        return False
