"""Seeded procedural generator of simulated buildings (hotel floors and apartments; no ROS).

:func:`generate_world` lays out rooms, doorways and walls per level and fills each room with
objects by rule, rejecting overlaps and layouts the robot could not get around; the same
seed always gives a byte-for-byte identical :class:`~sim_bridge.world.World`.
:func:`small_world` is a fixed two-room flat for fast tests. The data model itself lives in
:mod:`sim_bridge.world`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from oval_ros.robot import DEFAULT_ROBOT
from sim_bridge import catalog
from sim_bridge.world import (
    Floor,
    ObjectInstance,
    Part,
    Room,
    Vec3,
    Wall,
    World,
    boxes_overlap,
    part_aabb,
)


@dataclass(frozen=True)
class GeneratorConfig:
    """Tunable constants of :func:`generate_world` (lengths in metres)."""

    wall_thickness: float = 0.1
    wall_height: float = 2.6
    door_width: float = 1.0
    door_clear_depth: float = 1.0
    level_height: float = 4.0
    corridor_width: float = 2.0
    two_floor_probability: float = 0.3
    # The simulated robot: every placed object must stay reachable for it.
    robot_radius: float = DEFAULT_ROBOT.radius
    robot_height: float = DEFAULT_ROBOT.height
    object_gap: float = 0.05
    free_margin: float = 0.8
    reach_distance: float = 0.8
    grid_resolution: float = 0.05
    placement_tries: int = 40


@dataclass(frozen=True)
class _Door:
    """A gap in the wall line ``coord`` (along x if ``along_x``) from ``lo`` to ``hi``."""

    along_x: bool
    coord: float
    lo: float
    hi: float


class _NoFitError(Exception):
    """A candidate pose that cannot exist in this room (no room on that wall, no parent)."""


@dataclass(frozen=True)
class _Rule:
    category: str
    mode: str  # wall | mount | free | on | near
    lo: int
    hi: int
    parent: str | None = None
    size: Vec3 | None = None
    aligned: bool = False


_TV_STAND: Vec3 = (0.45, 1.2, 0.5)

ROOM_RULES: dict[str, tuple[_Rule, ...]] = {
    "bathroom": (
        _Rule("toilet", "wall", 1, 1), _Rule("sink", "wall", 1, 1),
        _Rule("shower|bathtub", "wall", 1, 1), _Rule("mirror", "mount", 1, 1, "sink"),
        _Rule("towel", "mount", 1, 2), _Rule("trash can", "wall", 1, 1),
    ),
    "kitchen": (
        _Rule("fridge", "wall", 1, 1), _Rule("oven", "wall", 1, 1), _Rule("sink", "wall", 1, 1),
        _Rule("cabinet", "wall", 2, 3), _Rule("microwave", "on", 1, 1, "cabinet", aligned=True),
        _Rule("kettle", "on", 1, 1, "cabinet|oven"), _Rule("cup", "on", 1, 3, "cabinet"),
        _Rule("trash can", "wall", 0, 1),
    ),
    "bedroom": (
        _Rule("bed", "wall", 1, 1), _Rule("nightstand", "wall", 1, 2),
        _Rule("lamp", "on", 1, 1, "nightstand"), _Rule("wardrobe", "wall", 1, 1),
        _Rule("pillow", "on", 1, 2, "bed", aligned=True),
        _Rule("book", "on", 1, 2, "nightstand|bed"),
        _Rule("potted plant", "wall", 0, 1),
    ),
    "living_room": (
        _Rule("sofa", "wall", 1, 1), _Rule("cabinet", "wall", 1, 1, size=_TV_STAND),
        _Rule("tv", "on", 1, 1, "cabinet", aligned=True), _Rule("coffee table", "free", 1, 1),
        _Rule("remote control", "on", 1, 2, "coffee table|sofa"),
        _Rule("armchair", "wall", 1, 2), _Rule("potted plant", "wall", 1, 2),
        _Rule("bookshelf", "wall", 1, 1), _Rule("book", "on", 1, 2, "coffee table|bookshelf"),
        _Rule("cup", "on", 0, 1, "coffee table"),
    ),
    "office": (
        _Rule("desk", "wall", 1, 2), _Rule("chair", "near", 1, 2, "desk"),
        _Rule("monitor", "on", 1, 1, "desk", aligned=True),
        _Rule("laptop", "on", 1, 1, "desk", aligned=True), _Rule("bookshelf", "wall", 1, 2),
        _Rule("book", "on", 1, 3, "desk|bookshelf"), _Rule("cup", "on", 1, 1, "desk"),
        _Rule("trash can", "wall", 0, 1), _Rule("potted plant", "wall", 0, 1),
    ),
    "dining_room": (
        _Rule("dining table", "free", 1, 1), _Rule("chair", "near", 2, 4, "dining table"),
        _Rule("vase", "on", 1, 1, "dining table"), _Rule("cup", "on", 1, 3, "dining table"),
        _Rule("cabinet", "wall", 0, 1), _Rule("potted plant", "wall", 1, 1),
    ),
    "corridor": (
        _Rule("bench", "wall", 1, 2), _Rule("potted plant", "wall", 1, 2),
        _Rule("trash can", "wall", 1, 1),
    ),
}

_WALL_PALETTE: tuple[Vec3, ...] = (
    (0.92, 0.90, 0.84), (0.80, 0.86, 0.92), (0.86, 0.92, 0.82), (0.95, 0.85, 0.78),
    (0.88, 0.82, 0.90), (0.78, 0.78, 0.76), (0.96, 0.93, 0.70), (0.72, 0.84, 0.82),
)
_FLOOR_PALETTE: dict[str, tuple[Vec3, ...]] = {
    "wet": ((0.80, 0.82, 0.84), (0.62, 0.70, 0.76), (0.86, 0.84, 0.78)),
    "dry": ((0.60, 0.44, 0.28), (0.45, 0.33, 0.22), (0.70, 0.58, 0.42), (0.50, 0.50, 0.52)),
}


def _r4(v: float) -> float:
    return round(float(v), 4)


def _jitter(rgb: Vec3, rng: np.random.Generator) -> Vec3:
    j = rng.uniform(-0.03, 0.03, size=3)
    return (
        _r4(min(1.0, max(0.0, rgb[0] + j[0]))),
        _r4(min(1.0, max(0.0, rgb[1] + j[1]))),
        _r4(min(1.0, max(0.0, rgb[2] + j[2]))),
    )


def _room(
    rid: int, rtype: str, floor: int, box: tuple[float, float, float, float],
    rng: np.random.Generator,
) -> Room:
    wall = _WALL_PALETTE[int(rng.integers(len(_WALL_PALETTE)))]
    pal = _FLOOR_PALETTE["wet" if rtype in ("bathroom", "kitchen") else "dry"]
    flo = pal[int(rng.integers(len(pal)))]
    x0, y0, x1, y1 = (_r4(v) for v in box)
    return Room(rid, rtype, floor, x0, y0, x1, y1, _jitter(wall, rng), _jitter(flo, rng))


def _door_on(
    along_x: bool, coord: float, lo: float, hi: float, cfg: GeneratorConfig,
    rng: np.random.Generator,
) -> _Door:
    """A door of ``cfg.door_width`` somewhere inside the shared wall interval [lo, hi]."""
    margin = 0.3 + cfg.wall_thickness + cfg.door_width / 2
    mid = float(rng.uniform(lo + margin, hi - margin)) if hi - lo > 2 * margin else (lo + hi) / 2
    return _Door(along_x, _r4(coord), _r4(mid - cfg.door_width / 2), _r4(mid + cfg.door_width / 2))


_ROOM_MIX: tuple[str, ...] = (
    "living_room", "kitchen", "bedroom", "bathroom", "office", "dining_room",
)


def _apartment_layout(
    floor: int, first_id: int, cfg: GeneratorConfig, rng: np.random.Generator
) -> tuple[list[Room], list[_Door]]:
    """Two rows of rooms; doors join neighbours in a row and at least one pair of rows."""
    cols = int(rng.integers(2, 4))
    xs = np.concatenate([[0.0], np.cumsum(np.round(rng.uniform(3.8, 5.0, cols), 1))])
    ys = np.concatenate([[0.0], np.cumsum(np.round(rng.uniform(3.8, 4.6, 2), 1))])
    types = list(rng.permutation(_ROOM_MIX))
    if "living_room" not in types[: 2 * cols]:
        types[0] = "living_room"
    rooms: list[Room] = []
    for r in range(2):
        for c in range(cols):
            box = (float(xs[c]), float(ys[r]), float(xs[c + 1]), float(ys[r + 1]))
            rooms.append(_room(first_id + len(rooms), str(types[r * cols + c]), floor, box, rng))
    doors = [
        _door_on(False, float(xs[c + 1]), float(ys[r]), float(ys[r + 1]), cfg, rng)
        for r in range(2) for c in range(cols - 1)
    ]
    must = int(rng.integers(cols))
    for c in range(cols):
        if c == must or rng.random() < 0.5:
            doors.append(_door_on(True, float(ys[1]), float(xs[c]), float(xs[c + 1]), cfg, rng))
    return rooms, doors


_HOTEL_MIX: tuple[str, ...] = (
    "bedroom", "bathroom", "office", "dining_room", "living_room", "kitchen", "bedroom",
    "bedroom",
)


def _hotel_layout(
    floor: int, first_id: int, cfg: GeneratorConfig, rng: np.random.Generator
) -> tuple[list[Room], list[_Door]]:
    """A corridor along x with rooms on both sides, each opening onto it."""
    n = int(rng.integers(3, 5))
    xs = np.concatenate([[0.0], np.cumsum(np.round(rng.uniform(3.6, 4.4, n), 1))])
    d_south, d_north = (float(v) for v in np.round(rng.uniform(4.0, 4.8, 2), 1))
    y_c0, y_c1 = d_south, d_south + cfg.corridor_width
    rooms = [_room(first_id, "corridor", floor, (0.0, y_c0, float(xs[-1]), y_c1), rng)]
    types = list(rng.permutation(_HOTEL_MIX))
    doors = []
    for side, (y0, y1, wall_y) in enumerate(((0.0, y_c0, y_c0), (y_c1, y_c1 + d_north, y_c1))):
        for c in range(n):
            box = (float(xs[c]), y0, float(xs[c + 1]), y1)
            rtype = str(types[(side * n + c) % len(types)])
            rooms.append(_room(first_id + len(rooms), rtype, floor, box, rng))
            doors.append(_door_on(True, wall_y, float(xs[c]), float(xs[c + 1]), cfg, rng))
    return rooms, doors


def _on_line(door: _Door, along_x: bool, coord: float) -> bool:
    return door.along_x == along_x and abs(door.coord - coord) < 1e-6


def _room_walls(room: Room, doors: list[_Door], z: float, cfg: GeneratorConfig) -> list[Wall]:
    """The room's own wall layer (half the wall thickness, inside the room, its colour)."""
    t = cfg.wall_thickness / 2
    rgba = (*room.wall_rgb, 1.0)
    hz = cfg.wall_height / 2
    walls = []
    edges = (
        (True, room.y_min, room.y_min + t / 2, room.x_min, room.x_max),
        (True, room.y_max, room.y_max - t / 2, room.x_min, room.x_max),
        (False, room.x_min, room.x_min + t / 2, room.y_min, room.y_max),
        (False, room.x_max, room.x_max - t / 2, room.y_min, room.y_max),
    )
    for along_x, line, center, lo, hi in edges:
        pieces = [(lo, hi)]
        for d in doors:
            if _on_line(d, along_x, line):
                pieces = [q for a, b in pieces for q in ((a, min(b, d.lo)), (max(a, d.hi), b))]
        for a, b in pieces:
            if b - a < 1e-3:
                continue
            a, b = _r4(a), _r4(b)  # exact ends so neighbouring layers meet without cracks
            mid, half = (a + b) / 2, (b - a) / 2
            if along_x:
                part = Part("box", (mid, _r4(center), _r4(z + hz)), (half, t / 2, hz), 0.0, rgba)
            else:
                part = Part("box", (_r4(center), mid, _r4(z + hz)), (t / 2, half, hz), 0.0, rgba)
            walls.append(Wall(room.floor, part))
    return walls


class _RoomFiller:
    """Places one room's objects by rule, rejecting overlaps and unreachable layouts."""

    def __init__(
        self, room: Room, doors: list[_Door], z: float, cfg: GeneratorConfig,
        rng: np.random.Generator, next_id: int,
    ) -> None:
        self.room, self.z, self.cfg, self.rng = room, z, cfg, rng
        self.next_id = next_id
        self.objects: list[ObjectInstance] = []
        # bottom-centre origin and size override of every placed object, by instance id
        self.origins: dict[int, tuple[Vec3, Vec3 | None]] = {}
        t = cfg.wall_thickness / 2
        self.inner = (room.x_min + t, room.y_min + t, room.x_max - t, room.y_max - t)
        self.door_zones: list[tuple[Vec3, Vec3]] = []
        self.door_seeds: list[tuple[float, float]] = []
        for d in doors:
            if d.along_x and room.x_min <= d.lo and d.hi <= room.x_max and (
                abs(d.coord - room.y_min) < 1e-6 or abs(d.coord - room.y_max) < 1e-6
            ):
                inward = 1.0 if abs(d.coord - room.y_min) < 1e-6 else -1.0
                self._add_door(d.lo, d.hi, d.coord, inward, True)
            elif not d.along_x and room.y_min <= d.lo and d.hi <= room.y_max and (
                abs(d.coord - room.x_min) < 1e-6 or abs(d.coord - room.x_max) < 1e-6
            ):
                inward = 1.0 if abs(d.coord - room.x_min) < 1e-6 else -1.0
                self._add_door(d.lo, d.hi, d.coord, inward, False)

    def _add_door(self, lo: float, hi: float, coord: float, inward: float, along_x: bool) -> None:
        depth = self.cfg.door_clear_depth
        a, b = sorted((coord, coord + inward * depth))
        mid = (lo + hi) / 2
        seed_c = coord + inward * 0.3
        if along_x:
            self.door_zones.append(((lo - 0.15, a, -1e3), (hi + 0.15, b, 1e3)))
            self.door_seeds.append((mid, seed_c))
        else:
            self.door_zones.append(((a, lo - 0.15, -1e3), (b, hi + 0.15, 1e3)))
            self.door_seeds.append((seed_c, mid))

    # -- candidate poses -------------------------------------------------------------
    def _wall_pose(self, lo: Vec3, hi: Vec3, side: int) -> tuple[float, float, float]:
        """Bottom-centre (x, y) and yaw of an object standing back to wall ``side``."""
        x0, y0, x1, y1 = self.inner
        g = 0.02
        back = -lo[0] + g
        if side == 0:  # south wall, facing +y
            yaw, span, fixed = math.pi / 2, (x0 + hi[1], x1 + lo[1]), y0 + back
        elif side == 1:  # north wall, facing -y
            yaw, span, fixed = -math.pi / 2, (x0 - lo[1], x1 - hi[1]), y1 - back
        elif side == 2:  # west wall, facing +x
            yaw, span, fixed = 0.0, (y0 - lo[1], y1 - hi[1]), x0 + back
        else:  # east wall, facing -x
            yaw, span, fixed = math.pi, (y0 + hi[1], y1 + lo[1]), x1 - back
        if span[1] <= span[0]:
            raise _NoFitError
        along = float(self.rng.uniform(span[0] + g, max(span[0] + g, span[1] - g)))
        if side in (0, 1):
            return along, fixed, yaw
        return fixed, along, yaw

    def _candidate(self, rule: _Rule, category: str) -> tuple[Vec3, float, int | None]:

        lo, hi = catalog.local_bounds(category, rule.size)
        spec = catalog.SPECS[category]
        if rule.mode in ("wall", "mount"):
            parent = self._pick_parent(rule.parent) if rule.parent else None
            if parent is not None:
                x, y, yaw = self._mount_over(parent, lo)
            else:
                x, y, yaw = self._wall_pose(lo, hi, int(self.rng.integers(4)))
            return (x, y, self.z + spec.mount_z), yaw, None
        if rule.mode == "free":
            x0, y0, x1, y1 = self.inner
            m = self.cfg.free_margin + max(hi[0] - lo[0], hi[1] - lo[1]) / 2
            if x1 - x0 < 2 * m or y1 - y0 < 2 * m:
                raise _NoFitError
            yaw = float(self.rng.integers(4)) * math.pi / 2
            return (float(self.rng.uniform(x0 + m, x1 - m)),
                    float(self.rng.uniform(y0 + m, y1 - m)), self.z), yaw, None
        parent = self._pick_parent(rule.parent or "")
        if parent is None:
            raise _NoFitError
        if rule.mode == "on":
            return self._on_pose(parent, category, lo, hi, rule.aligned)
        return self._near_pose(parent, lo, hi)

    def _pick_parent(self, names: str) -> ObjectInstance | None:
        options = [o for o in self.objects if o.category in names.split("|")]
        if not options:
            return None
        return options[int(self.rng.integers(len(options)))]

    def _mount_over(self, parent: ObjectInstance, lo: Vec3) -> tuple[float, float, float]:
        """On the wall behind ``parent`` (which stands back to a wall), same facing."""

        (px, py, _), psize = self.origins[parent.instance_id]
        plo, _ = catalog.local_bounds(parent.category, psize)
        back = plo[0] - lo[0]
        return px + math.cos(parent.yaw) * back, py + math.sin(parent.yaw) * back, parent.yaw

    def _on_pose(
        self, parent: ObjectInstance, category: str, lo: Vec3, hi: Vec3, aligned: bool
    ) -> tuple[Vec3, float, int | None]:
        """Standing on the parent's support rectangle, yaw a multiple of 90 degrees."""

        support = catalog.SPECS[parent.category].support
        if support is None:
            raise _NoFitError
        (px, py, pz), psize = self.origins[parent.instance_id]
        sx0, sx1, sy0, sy1, sz = support
        if psize is not None:  # a resized parent scales its support rectangle
            nom = catalog.SPECS[parent.category].size
            fx, fy, fz = psize[0] / nom[0], psize[1] / nom[1], psize[2] / nom[2]
            sx0, sx1, sy0, sy1, sz = sx0 * fx, sx1 * fx, sy0 * fy, sy1 * fy, sz * fz
        k = 0 if aligned else int(self.rng.integers(4))
        if k % 2:  # child's local y runs along the parent's x
            ex0, ex1, ey0, ey1 = -hi[1], -lo[1], lo[0], hi[0]
        else:
            ex0, ex1, ey0, ey1 = lo[0], hi[0], lo[1], hi[1]
        if k >= 2:
            ex0, ex1, ey0, ey1 = -ex1, -ex0, -ey1, -ey0
        ax, bx = sx0 - ex0, sx1 - ex1
        ay, by = sy0 - ey0, sy1 - ey1
        if bx < ax or by < ay:
            raise _NoFitError
        lx = float(self.rng.uniform(ax, bx))
        ly = float(self.rng.uniform(ay, by))
        c, s = math.cos(parent.yaw), math.sin(parent.yaw)
        origin = (px + c * lx - s * ly, py + s * lx + c * ly, pz + sz)
        return origin, parent.yaw + k * math.pi / 2, parent.instance_id

    def _near_pose(
        self, parent: ObjectInstance, lo: Vec3, hi: Vec3
    ) -> tuple[Vec3, float, int | None]:
        """A chair just outside one of the parent's free sides, facing it."""

        (px, py, _), psize = self.origins[parent.instance_id]
        plo, phi = catalog.local_bounds(parent.category, psize)
        sides = [0] if parent.category == "desk" else [0, 1, 2, 3]
        side = sides[int(self.rng.integers(len(sides)))]
        g = 0.05  # gap between the chair's front edge (local hi[0]) and the parent
        if side in (0, 1):  # +x / -x of the parent
            lx = phi[0] + hi[0] + g if side == 0 else plo[0] - hi[0] - g
            ly = float(self.rng.uniform(plo[1] + 0.3, phi[1] - 0.3))
            rel = math.pi if side == 0 else 0.0
        else:  # +y / -y of the parent
            lx = float(self.rng.uniform(plo[0] + 0.3, phi[0] - 0.3))
            ly = phi[1] + hi[0] + g if side == 2 else plo[1] - hi[0] - g
            rel = -math.pi / 2 if side == 2 else math.pi / 2
        c, s = math.cos(parent.yaw), math.sin(parent.yaw)
        origin = (px + c * lx - s * ly, py + s * lx + c * ly, self.z)
        return origin, parent.yaw + rel, None

    # -- acceptance ------------------------------------------------------------------
    def _blocks(self, obj: ObjectInstance) -> bool:
        """Whether the robot (a cylinder up to robot_height) can bump into ``obj``."""
        return min(part_aabb(p)[0][2] for p in obj.parts) < self.z + self.cfg.robot_height

    def _fits(self, obj: ObjectInstance, walls: list[Wall]) -> bool:
        x0, y0, x1, y1 = self.inner
        boxes = [part_aabb(p) for p in obj.parts]
        for lo, hi in boxes:
            if lo[0] < x0 - 1e-6 or lo[1] < y0 - 1e-6 or hi[0] > x1 + 1e-6 or hi[1] > y1 + 1e-6:
                return False
            if hi[2] > self.z + self.cfg.wall_height:
                return False
        gap = self.cfg.object_gap
        for other in self.objects:
            for q in other.parts:
                qb = part_aabb(q)
                if any(boxes_overlap(b, qb, gap) for b in boxes):
                    return False
        for w in walls:
            wb = part_aabb(w.part)
            if any(boxes_overlap(b, wb) for b in boxes):
                return False
        if self._blocks(obj):
            for zone in self.door_zones:
                if any(boxes_overlap(b, zone) for b in boxes):
                    return False
        return True

    def navigable(self, objects: list[ObjectInstance]) -> bool:
        """All doorways connected and every object approachable within reach_distance."""
        res, r = self.cfg.grid_resolution, self.cfg.robot_radius
        x0, y0, x1, y1 = self.inner
        xs = np.arange(x0 + r + res / 2, x1 - r, res)
        ys = np.arange(y0 + r + res / 2, y1 - r, res)
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        free = np.ones(gx.shape, dtype=bool)
        for obj in objects:
            if not self._blocks(obj):
                continue
            for p in obj.parts:
                lo, hi = part_aabb(p)
                dx = np.maximum(np.maximum(lo[0] - gx, gx - hi[0]), 0.0)
                dy = np.maximum(np.maximum(lo[1] - gy, gy - hi[1]), 0.0)
                free &= dx * dx + dy * dy > r * r
        labels, _ = ndimage.label(free)
        seeds = self.door_seeds or [self.room.center]
        ids: set[int] = set()
        for sx, sy in seeds:
            i = round((sx - xs[0]) / res)
            j = round((sy - ys[0]) / res)
            i, j = min(max(i, 0), len(xs) - 1), min(max(j, 0), len(ys) - 1)
            ids.add(int(labels[i, j]))
        if len(ids) != 1 or 0 in ids:
            return False
        reach = labels == ids.pop()
        d2 = self.cfg.reach_distance ** 2
        for obj in objects:
            near = np.zeros_like(reach)
            for p in obj.parts:
                lo, hi = part_aabb(p)
                dx = np.maximum(np.maximum(lo[0] - gx, gx - hi[0]), 0.0)
                dy = np.maximum(np.maximum(lo[1] - gy, gy - hi[1]), 0.0)
                near |= dx * dx + dy * dy <= d2
            if not (near & reach).any():
                return False
        return True

    def fill(self, walls: list[Wall]) -> list[ObjectInstance]:

        for rule in ROOM_RULES[self.room.room_type]:
            count = int(self.rng.integers(rule.lo, rule.hi + 1))
            for _ in range(count):
                options = rule.category.split("|")
                category = options[int(self.rng.integers(len(options)))]
                color_name, rgb = catalog.pick_color(category, self.rng)
                for _ in range(self.cfg.placement_tries):
                    try:
                        origin, yaw, support = self._candidate(rule, category)
                    except _NoFitError:
                        break
                    obj = self._make(category, origin, yaw, color_name, rgb, support, rule.size)
                    if not self._fits(obj, walls):
                        continue
                    if self._blocks(obj) and not self.navigable([*self.objects, obj]):
                        continue
                    self.objects.append(obj)
                    self.origins[obj.instance_id] = (origin, rule.size)
                    self.next_id += 1
                    break
        return self.objects

    def _make(
        self, category: str, origin: Vec3, yaw: float, color_name: str, rgb: Vec3,
        support: int | None, size: Vec3 | None,
    ) -> ObjectInstance:
        return make_object(self.next_id, category, self.room, origin, yaw, color_name, rgb,
                           support, size)


def make_object(
    instance_id: int, category: str, room: Room, origin: Vec3, yaw: float, color_name: str,
    color_rgb: Vec3, supported_by: int | None = None, size: Vec3 | None = None,
) -> ObjectInstance:
    """An instance of ``category`` whose bottom centre is at ``origin`` (world frame)."""

    yaw = math.atan2(math.sin(yaw), math.cos(yaw))
    origin = (_r4(origin[0]), _r4(origin[1]), _r4(origin[2]))
    parts = catalog.build_parts(category, origin, yaw, color_rgb, size)
    lo, hi = catalog.local_bounds(category, size)
    mx, my, mz = ((lo[i] + hi[i]) / 2 for i in range(3))
    c, s = math.cos(yaw), math.sin(yaw)
    position = (_r4(origin[0] + c * mx - s * my), _r4(origin[1] + s * mx + c * my),
                _r4(origin[2] + mz))
    full = (_r4(hi[0] - lo[0]), _r4(hi[1] - lo[1]), _r4(hi[2] - lo[2]))
    return ObjectInstance(instance_id, category, room.room_id, room.floor, position, yaw, full,
                          color_name, color_rgb, parts, supported_by)


def generate_world(
    seed: int, kind: str | None = None, floors: int | None = None, name: str | None = None,
    config: GeneratorConfig | None = None,
) -> World:
    """A procedural hotel or apartment, byte-for-byte reproducible from ``seed``.

    Levels are stacked ``level_height`` apart with no stairs between them; each has its
    own layout. ``kind`` and ``floors`` default to seeded choices.
    """
    cfg = config or GeneratorConfig()
    rng = np.random.default_rng(seed)
    if kind is None:
        kind = "hotel" if rng.random() < 0.5 else "apartment"
    if kind not in ("hotel", "apartment"):
        raise ValueError(f"kind must be 'hotel' or 'apartment', not {kind!r}")
    if floors is None:
        floors = 2 if rng.random() < cfg.two_floor_probability else 1
    if not 1 <= floors <= 4:
        raise ValueError(f"floors must be 1..4, not {floors}")
    layout = _hotel_layout if kind == "hotel" else _apartment_layout
    levels: list[Floor] = []
    rooms: list[Room] = []
    walls: list[Wall] = []
    objects: list[ObjectInstance] = []
    for f in range(floors):
        z = _r4(f * cfg.level_height)
        levels.append(Floor(f, z))
        f_rooms, doors = layout(f, len(rooms) + 1, cfg, rng)
        f_walls = [w for room in f_rooms for w in _room_walls(room, doors, z, cfg)]
        for room in f_rooms:
            filler = _RoomFiller(room, doors, z, cfg, rng, len(objects) + 1)
            objects.extend(filler.fill(f_walls))
        rooms.extend(f_rooms)
        walls.extend(f_walls)
    return World(name or f"{kind}_{seed}", seed, kind, tuple(levels), tuple(rooms),
                 tuple(walls), tuple(objects))


def small_world() -> World:
    """A fixed 6 x 4 m flat (kitchen + living room, seven objects) for fast tests."""
    cfg = GeneratorConfig()
    grey, white = (0.55, 0.55, 0.57), (0.93, 0.93, 0.91)
    kitchen = Room(1, "kitchen", 0, 0.0, 0.0, 3.0, 4.0, (0.92, 0.9, 0.84), (0.8, 0.82, 0.84))
    living = Room(2, "living_room", 0, 3.0, 0.0, 6.0, 4.0, (0.8, 0.86, 0.92), (0.6, 0.44, 0.28))
    doors = [_Door(False, 3.0, 1.5, 2.5)]
    walls = [w for r in (kitchen, living) for w in _room_walls(r, doors, 0.0, cfg)]
    half = math.pi / 2
    fridge = make_object(1, "fridge", kitchen, (0.395, 3.2, 0.0), 0.0, "white", white)
    cabinet = make_object(2, "cabinet", kitchen, (1.5, 0.345, 0.0), half, "brown",
                          (0.45, 0.29, 0.16))
    cup = make_object(3, "cup", kitchen, (1.3, 0.35, 0.9), half, "red", (0.78, 0.16, 0.14), 2)
    sofa = make_object(4, "sofa", living, (5.47, 2.0, 0.0), math.pi, "blue", (0.18, 0.32, 0.72))
    table = make_object(5, "coffee table", living, (4.3, 2.0, 0.0), 0.0, "grey", grey)
    remote = make_object(6, "remote control", living, (4.3, 2.1, 0.45), 0.0, "black",
                         (0.12, 0.12, 0.13), 5)
    plant = make_object(7, "potted plant", living, (3.35, 3.6, 0.0), 0.0, "white", white)
    objects = (fridge, cabinet, cup, sofa, table, remote, plant)
    return World("small", 0, "apartment", (Floor(0, 0.0),), (kitchen, living), tuple(walls),
                 objects)
