"""Builds a World into a pybullet DIRECT client (no ROS).

One pybullet body per object instance (its parts are fixed links) so the segmentation
buffer names instances; one body per wall segment, floor slab and ceiling. ``seg_lut``
turns pybullet body ids into the World's segmentation codes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from oval_ros.robot import DEFAULT_ROBOT
from sim_bridge.world import SEG_FLOOR, SEG_NONE, SEG_WALL, Part, World


@dataclass(frozen=True)
class SceneConfig:
    """Geometry the World leaves implicit: slab thickness, ceiling colour."""

    slab_thickness: float = 0.1
    ceiling_rgb: tuple[float, float, float] = (0.96, 0.96, 0.95)
    robot_radius: float = DEFAULT_ROBOT.radius
    robot_height: float = DEFAULT_ROBOT.height
    ground_clearance: float = 0.02


@dataclass
class Scene:
    """A built pybullet world: client id, collision robot and the segmentation lookup."""

    client: int
    robot: int
    seg_lut: NDArray[np.int32]
    obstacles: frozenset[int]
    config: SceneConfig
    object_bodies: dict[int, int] = field(default_factory=dict)

    def close(self) -> None:
        """Disconnect the client (idempotent)."""
        if p.isConnected(self.client):
            p.disconnect(self.client)


def _quat(yaw: float) -> list[float]:
    return [0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)]


def _shapes(part: Part, client: int) -> tuple[int, int]:
    """(collision, visual) shape ids of one primitive part."""
    rgba = list(part.rgba)
    if part.shape == "cylinder":
        r, _, hh = part.half_extents
        col = p.createCollisionShape(p.GEOM_CYLINDER, radius=r, height=2 * hh,
                                     physicsClientId=client)
        vis = p.createVisualShape(p.GEOM_CYLINDER, radius=r, length=2 * hh, rgbaColor=rgba,
                                  physicsClientId=client)
    elif part.shape == "box":
        half = list(part.half_extents)
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=rgba,
                                  physicsClientId=client)
    else:
        raise ValueError(f"unknown part shape {part.shape!r}")
    return col, vis


def _single(part: Part, client: int) -> int:
    col, vis = _shapes(part, client)
    return int(p.createMultiBody(0.0, col, vis, list(part.center), _quat(part.yaw),
                                 physicsClientId=client))


def _compound(parts: tuple[Part, ...], client: int) -> int:
    """One body: the first part is the base, the others fixed links placed in its frame."""
    base = parts[0]
    col0, vis0 = _shapes(base, client)
    c, s = math.cos(-base.yaw), math.sin(-base.yaw)
    cols, viss, poss, orns = [], [], [], []
    for part in parts[1:]:
        col, vis = _shapes(part, client)
        dx, dy = part.center[0] - base.center[0], part.center[1] - base.center[1]
        cols.append(col)
        viss.append(vis)
        poss.append([c * dx - s * dy, s * dx + c * dy, part.center[2] - base.center[2]])
        orns.append(_quat(part.yaw - base.yaw))
    n = len(cols)
    return int(p.createMultiBody(
        0.0, col0, vis0, list(base.center), _quat(base.yaw),
        linkMasses=[0.0] * n, linkCollisionShapeIndices=cols, linkVisualShapeIndices=viss,
        linkPositions=poss, linkOrientations=orns,
        linkInertialFramePositions=[[0.0, 0.0, 0.0]] * n,
        linkInertialFrameOrientations=[[0.0, 0.0, 0.0, 1.0]] * n,
        linkParentIndices=[0] * n, linkJointTypes=[p.JOINT_FIXED] * n,
        linkJointAxis=[[0.0, 0.0, 1.0]] * n, physicsClientId=client,
    ))


def build_scene(world: World, config: SceneConfig | None = None) -> Scene:
    """A fresh DIRECT client holding ``world`` and an invisible collision cylinder robot."""
    cfg = config or SceneConfig()
    client = p.connect(p.DIRECT)
    codes: dict[int, int] = {}
    obstacles: set[int] = set()
    # TinyRenderer draws bodies in creation order with a depth test: nearest-first
    # (objects, then walls, then floors and ceilings) rejects hidden pixels before shading
    # them. The images are the same bit for bit; rendering is 2-8 % faster.
    object_bodies = {}
    for obj in world.objects:
        uid = _compound(obj.parts, client) if len(obj.parts) > 1 else _single(obj.parts[0],
                                                                               client)
        codes[uid] = obj.instance_id
        obstacles.add(uid)
        object_bodies[obj.instance_id] = uid
    for wall in world.walls:
        uid = _single(wall.part, client)
        codes[uid] = SEG_WALL
        obstacles.add(uid)
    t = cfg.slab_thickness
    for room in world.rooms:
        z = world.floor_z(room.floor)
        slab = Part("box", ((room.x_min + room.x_max) / 2, (room.y_min + room.y_max) / 2,
                            z - t / 2),
                    ((room.x_max - room.x_min) / 2, (room.y_max - room.y_min) / 2, t / 2), 0.0,
                    (*room.floor_rgb, 1.0))
        codes[_single(slab, client)] = SEG_FLOOR
    for level in world.floors:
        tops = [w.part.center[2] + w.part.half_extents[2] for w in world.walls
                if w.floor == level.index]
        if not tops:
            continue
        x0, y0, x1, y1 = world.floor_bounds(level.index)
        ceiling = Part("box", ((x0 + x1) / 2, (y0 + y1) / 2, max(tops) + t / 2),
                       ((x1 - x0) / 2, (y1 - y0) / 2, t / 2), 0.0, (*cfg.ceiling_rgb, 1.0))
        codes[_single(ceiling, client)] = SEG_FLOOR
    robot_shape = p.createCollisionShape(p.GEOM_CYLINDER, radius=cfg.robot_radius,
                                         height=cfg.robot_height, physicsClientId=client)
    robot = int(p.createMultiBody(0.0, robot_shape, -1, [0.0, 0.0, -100.0],
                                  physicsClientId=client))
    p.performCollisionDetection(physicsClientId=client)  # fresh broadphase boxes
    lut = np.full(max([*codes, robot]) + 2, SEG_NONE, dtype=np.int32)
    for uid, code in codes.items():
        lut[uid + 1] = code
    return Scene(client, robot, lut, frozenset(obstacles), cfg, object_bodies)
