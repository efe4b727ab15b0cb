"""The simulated building's data model: floors, rooms, walls and object instances (no ROS).

Everything is in the map frame (x, y on the ground, z up, metres). A World is immutable
and round-trips through JSON; :mod:`sim_bridge.world_generator` builds them, byte-for-byte
reproducibly from a seed.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from typing import Any

SEG_NONE = -1
SEG_WALL = -2
SEG_FLOOR = -3

Vec3 = tuple[float, float, float]
Rgba = tuple[float, float, float, float]


def _vec(values: Any) -> tuple[float, ...]:
    return tuple(float(v) for v in values)


@dataclass(frozen=True)
class Part:
    """One primitive: 'box' (half extents x, y, z) or 'cylinder' (radius, radius, half height)."""

    shape: str
    center: Vec3
    half_extents: Vec3
    yaw: float
    rgba: Rgba

    def to_dict(self) -> dict[str, Any]:
        return {
            "shape": self.shape,
            "center": list(self.center),
            "half_extents": list(self.half_extents),
            "yaw": self.yaw,
            "rgba": list(self.rgba),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Part:
        return cls(
            str(d["shape"]),
            _vec(d["center"]),  # type: ignore[arg-type]
            _vec(d["half_extents"]),  # type: ignore[arg-type]
            float(d["yaw"]),
            _vec(d["rgba"]),  # type: ignore[arg-type]
        )


@dataclass(frozen=True)
class ObjectInstance:
    """One object; ``position`` is its 3-D box centre, ``size`` the full box extents."""

    instance_id: int
    category: str
    room_id: int
    floor: int
    position: Vec3
    yaw: float
    size: Vec3
    color_name: str
    color_rgb: Vec3
    parts: tuple[Part, ...]
    supported_by: int | None

    def to_dict(self) -> dict[str, Any]:
        return {
            "instance_id": self.instance_id,
            "category": self.category,
            "room_id": self.room_id,
            "floor": self.floor,
            "position": list(self.position),
            "yaw": self.yaw,
            "size": list(self.size),
            "color_name": self.color_name,
            "color_rgb": list(self.color_rgb),
            "parts": [p.to_dict() for p in self.parts],
            "supported_by": self.supported_by,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ObjectInstance:
        sup = d.get("supported_by")
        return cls(
            int(d["instance_id"]),
            str(d["category"]),
            int(d["room_id"]),
            int(d["floor"]),
            _vec(d["position"]),  # type: ignore[arg-type]
            float(d["yaw"]),
            _vec(d["size"]),  # type: ignore[arg-type]
            str(d["color_name"]),
            _vec(d["color_rgb"]),  # type: ignore[arg-type]
            tuple(Part.from_dict(p) for p in d["parts"]),
            None if sup is None else int(sup),
        )


@dataclass(frozen=True)
class Room:
    """An axis-aligned room on one floor, with its wall and floor colours."""

    room_id: int
    room_type: str
    floor: int
    x_min: float
    y_min: float
    x_max: float
    y_max: float
    wall_rgb: Vec3
    floor_rgb: Vec3

    def contains(self, x: float, y: float) -> bool:
        return self.x_min <= x <= self.x_max and self.y_min <= y <= self.y_max

    @property
    def center(self) -> tuple[float, float]:
        return ((self.x_min + self.x_max) / 2.0, (self.y_min + self.y_max) / 2.0)

    def to_dict(self) -> dict[str, Any]:
        return {
            "room_id": self.room_id,
            "room_type": self.room_type,
            "floor": self.floor,
            "x_min": self.x_min,
            "y_min": self.y_min,
            "x_max": self.x_max,
            "y_max": self.y_max,
            "wall_rgb": list(self.wall_rgb),
            "floor_rgb": list(self.floor_rgb),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Room:
        return cls(
            int(d["room_id"]),
            str(d["room_type"]),
            int(d["floor"]),
            float(d["x_min"]),
            float(d["y_min"]),
            float(d["x_max"]),
            float(d["y_max"]),
            _vec(d["wall_rgb"]),  # type: ignore[arg-type]
            _vec(d["floor_rgb"]),  # type: ignore[arg-type]
        )


@dataclass(frozen=True)
class Wall:
    """One wall segment (doorway gaps already cut out) on one floor."""

    floor: int
    part: Part

    def to_dict(self) -> dict[str, Any]:
        return {"floor": self.floor, "part": self.part.to_dict()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Wall:
        return cls(int(d["floor"]), Part.from_dict(d["part"]))


@dataclass(frozen=True)
class Floor:
    """One level; ``z`` is the height of its floor surface in the map frame."""

    index: int
    z: float

    def to_dict(self) -> dict[str, Any]:
        return {"index": self.index, "z": self.z}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Floor:
        return cls(int(d["index"]), float(d["z"]))


@dataclass(frozen=True)
class World:
    """A whole building: levels, rooms, walls and objects."""

    name: str
    seed: int
    kind: str
    floors: tuple[Floor, ...]
    rooms: tuple[Room, ...]
    walls: tuple[Wall, ...]
    objects: tuple[ObjectInstance, ...]

    def objects_of(self, category: str) -> list[ObjectInstance]:
        """All instances of ``category``."""
        return [o for o in self.objects if o.category == category]

    def object_by_id(self, instance_id: int) -> ObjectInstance | None:
        """The instance with ``instance_id`` or None."""
        for o in self.objects:
            if o.instance_id == instance_id:
                return o
        return None

    def room_at(self, x: float, y: float, floor: int) -> Room | None:
        """The room containing (x, y) on ``floor`` (first match), or None."""
        for r in self.rooms:
            if r.floor == floor and r.contains(x, y):
                return r
        return None

    def floor_z(self, floor: int) -> float:
        """Height of a level's floor surface."""
        for f in self.floors:
            if f.index == floor:
                return f.z
        raise ValueError(f"world {self.name!r} has no floor {floor}")

    def floor_bounds(self, floor: int) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) over the rooms of ``floor``."""
        rooms = [r for r in self.rooms if r.floor == floor]
        if not rooms:
            raise ValueError(f"world {self.name!r} has no floor {floor}")
        return (
            min(r.x_min for r in rooms),
            min(r.y_min for r in rooms),
            max(r.x_max for r in rooms),
            max(r.y_max for r in rooms),
        )

    def categories(self) -> list[str]:
        """Sorted distinct object categories."""
        return sorted({o.category for o in self.objects})

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "seed": self.seed,
            "kind": self.kind,
            "floors": [f.to_dict() for f in self.floors],
            "rooms": [r.to_dict() for r in self.rooms],
            "walls": [w.to_dict() for w in self.walls],
            "objects": [o.to_dict() for o in self.objects],
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> World:
        return cls(
            str(d["name"]),
            int(d["seed"]),
            str(d["kind"]),
            tuple(Floor.from_dict(f) for f in d["floors"]),
            tuple(Room.from_dict(r) for r in d["rooms"]),
            tuple(Wall.from_dict(w) for w in d["walls"]),
            tuple(ObjectInstance.from_dict(o) for o in d["objects"]),
        )

    def to_json(self) -> str:
        """Canonical JSON (sorted keys, no whitespace)."""
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))

    @classmethod
    def from_json(cls, text: str) -> World:
        return cls.from_dict(json.loads(text))

    def content_hash(self) -> str:
        """sha256 hex digest of the canonical JSON."""
        return hashlib.sha256(self.to_json().encode("utf-8")).hexdigest()


def part_aabb(part: Part) -> tuple[Vec3, Vec3]:
    """Axis-aligned (lo, hi) corners of a part in the world frame (exact for any yaw)."""
    hx, hy, hz = part.half_extents
    if part.shape == "cylinder":
        ex, ey = hx, hx
    else:
        c, s = abs(math.cos(part.yaw)), abs(math.sin(part.yaw))
        ex, ey = c * hx + s * hy, s * hx + c * hy
    x, y, z = part.center
    return (x - ex, y - ey, z - hz), (x + ex, y + ey, z + hz)


def boxes_overlap(
    a: tuple[Vec3, Vec3], b: tuple[Vec3, Vec3], margin_xy: float = 0.0, tol: float = 1e-6
) -> bool:
    """True if two AABBs share volume (touching faces do not count)."""
    for i in range(3):
        m = margin_xy if i < 2 else 0.0
        if a[0][i] >= b[1][i] + m - tol or b[0][i] >= a[1][i] + m - tol:
            return False
    return True
