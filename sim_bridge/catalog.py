"""Object categories built from primitive parts, with named colour variants (no ROS).

Every category has a nominal size (full extents, local frame: x = the side it faces,
y = left, z = up; origin at the bottom centre) and a builder that returns its parts in
that local frame. :func:`build_parts` places them in the world.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sim_bridge.world import Part, Rgba, Vec3

CATEGORIES: tuple[str, ...] = (
    "toilet", "sink", "shower", "towel", "bathtub", "mirror", "fridge", "oven", "microwave",
    "kettle", "cup", "cabinet", "bed", "nightstand", "lamp", "wardrobe", "pillow", "sofa",
    "tv", "coffee table", "remote control", "armchair", "potted plant", "bookshelf", "book",
    "desk", "chair", "monitor", "laptop", "dining table", "vase", "trash can", "bench",
)

ROOM_TYPES: tuple[str, ...] = (
    "bedroom", "bathroom", "kitchen", "living_room", "office", "dining_room", "corridor",
)

COLORS: dict[str, Vec3] = {
    "white": (0.93, 0.93, 0.91),
    "grey": (0.55, 0.55, 0.57),
    "black": (0.12, 0.12, 0.13),
    "red": (0.78, 0.16, 0.14),
    "green": (0.22, 0.58, 0.25),
    "blue": (0.18, 0.32, 0.72),
    "yellow": (0.92, 0.80, 0.20),
    "brown": (0.45, 0.29, 0.16),
    "beige": (0.86, 0.78, 0.62),
    "orange": (0.92, 0.50, 0.14),
    "pink": (0.90, 0.55, 0.65),
    "purple": (0.48, 0.27, 0.60),
    "silver": (0.75, 0.76, 0.78),
}

_WOOD = (0.52, 0.36, 0.22)
_DARK = (0.10, 0.10, 0.11)
_METAL = (0.70, 0.71, 0.73)
_PORCELAIN = (0.95, 0.95, 0.95)

LocalPart = tuple[str, Vec3, Vec3, Vec3]  # shape, centre, half extents, rgb
Builder = Callable[[Vec3, Vec3], list[LocalPart]]


@dataclass(frozen=True)
class CategorySpec:
    """Nominal size, colour choices and support surface of one category.

    ``support`` is (x_lo, x_hi, y_lo, y_hi, z) in the local frame: the rectangle other
    objects may stand on, or None. ``mount_z`` is the bottom height of wall-hung objects.
    """

    name: str
    size: Vec3
    colors: tuple[str, ...]
    builder: Builder
    support: tuple[float, float, float, float, float] | None = None
    mount_z: float = 0.0


def _box(c: Vec3, h: Vec3, rgb: Vec3) -> LocalPart:
    return ("box", c, h, rgb)


def _cyl(c: Vec3, r: float, hh: float, rgb: Vec3) -> LocalPart:
    return ("cylinder", c, (r, r, hh), rgb)


def _legs(sx: float, sy: float, h: float, t: float, rgb: Vec3) -> list[LocalPart]:
    """Four square legs of height ``h`` at the corners of an sx x sy footprint."""
    dx, dy = sx / 2 - t, sy / 2 - t
    return [_box((i * dx, j * dy, h / 2), (t, t, h / 2), rgb) for i in (-1, 1) for j in (-1, 1)]


def _toilet(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, sy, sz = s
    return [
        _box((0.05, 0.0, 0.2), (sx * 0.3, sy * 0.3, 0.2), c),
        _cyl((0.08, 0.0, 0.42), sy * 0.48, 0.04, c),
        _box((-sx / 2 + 0.1, 0.0, (sz + 0.2) / 2), (0.1, sy / 2, (sz - 0.2) / 2), c),
    ]


def _sink(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, sy, sz = s
    body = sz - 0.22
    return [
        _box((0.0, 0.0, body / 2), (sx / 2 - 0.04, sy / 2 - 0.04, body / 2), c),
        _box((0.0, 0.0, body + 0.04), (sx / 2, sy / 2, 0.04), _PORCELAIN),
        _cyl((-sx / 2 + 0.06, 0.0, body + 0.08 + 0.07), 0.015, 0.07, _METAL),
    ]


def _shower(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, sy, sz = s
    return [
        _box((0.0, 0.0, 0.05), (sx / 2, sy / 2, 0.05), _PORCELAIN),
        _box((-sx / 2 + 0.02, 0.0, sz / 2), (0.02, sy / 2, sz / 2), c),
        _cyl((-sx / 2 + 0.12, 0.0, sz - 0.1), 0.1, 0.02, _METAL),
    ]


def _towel(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, sy, sz = s
    return [
        _cyl((0.0, 0.0, sz - 0.02), 0.02, 0.02, _METAL),
        _box((0.0, 0.0, sz / 2 - 0.02), (sx / 2, sy / 2, sz / 2 - 0.02), c),
    ]


def _bathtub(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, sy, sz = s
    w = 0.06
    return [
        _box((0.0, 0.0, 0.08), (sx / 2, sy / 2, 0.08), c),
        _box((sx / 2 - w, 0.0, sz / 2), (w, sy / 2, sz / 2), c),
        _box((-sx / 2 + w, 0.0, sz / 2), (w, sy / 2, sz / 2), c),
        _box((0.0, sy / 2 - w, sz / 2), (sx / 2 - 2 * w, w, sz / 2), c),
        _box((0.0, -sy / 2 + w, sz / 2), (sx / 2 - 2 * w, w, sz / 2), c),
    ]


def _mirror(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, sy, sz = s
    return [
        _box((0.0, 0.0, sz / 2), (sx / 2, sy / 2, sz / 2), c),
        _box((sx / 2 - 0.003, 0.0, sz / 2), (0.004, sy / 2 - 0.04, sz / 2 - 0.04), _METAL),
    ]


def _fridge(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, sy, sz = s
    return [
        _box((0.0, 0.0, sz / 2), (sx / 2, sy / 2, sz / 2), c),
        _box((sx / 2, 0.0, sz * 0.62), (0.004, sy / 2 - 0.01, 0.006), _DARK),
        _box((sx / 2 + 0.02, sy / 2 - 0.08, sz * 0.45), (0.02, 0.015, 0.2), _METAL),
    ]


def _oven(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, sy, sz = s
    return [
        _box((0.0, 0.0, sz / 2), (sx / 2, sy / 2, sz / 2), c),
        _box((sx / 2, 0.0, sz * 0.42), (0.005, sy / 2 - 0.08, sz * 0.22), _DARK),
        _box((sx / 2, 0.0, sz - 0.06), (0.005, sy / 2 - 0.03, 0.04), _METAL),
    ]


def _microwave(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, sy, sz = s
    return [
        _box((0.0, 0.0, sz / 2), (sx / 2, sy / 2, sz / 2), c),
        _box((sx / 2, 0.04, sz / 2), (0.004, sy * 0.32, sz * 0.36), _DARK),
    ]


def _kettle(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, _sy, sz = s
    return [
        _cyl((0.0, 0.0, sz * 0.42), sx * 0.4, sz * 0.42, c),
        _box((-sx * 0.42, 0.0, sz * 0.6), (sx * 0.08, 0.015, sz * 0.3), _DARK),
        _cyl((0.0, 0.0, sz * 0.9), sx * 0.2, sz * 0.06, _DARK),
    ]


def _cup(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, _sy, sz = s
    return [
        _cyl((0.0, 0.0, sz / 2), sx * 0.36, sz / 2, c),
        _box((-sx * 0.42, 0.0, sz / 2), (sx * 0.08, 0.008, sz * 0.3), c),
    ]


def _cabinet(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, sy, sz = s
    return [
        _box((0.0, 0.0, (sz - 0.04) / 2), (sx / 2, sy / 2, (sz - 0.04) / 2), c),
        _box((0.0, 0.0, sz - 0.02), (sx / 2, sy / 2, 0.02), _DARK),
        _box((sx / 2, 0.0, sz * 0.5), (0.006, 0.005, sz * 0.4), _DARK),
    ]


def _bed(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, sy, sz = s
    return [
        _box((0.0, 0.0, 0.15), (sx / 2, sy / 2, 0.15), _WOOD),
        _box((0.05, 0.0, 0.3 + (sz - 0.3) / 2), (sx / 2 - 0.05, sy / 2 - 0.03, (sz - 0.3) / 2),
             c),
        _box((-sx / 2 + 0.04, 0.0, 0.5), (0.04, sy / 2, 0.5), _WOOD),
    ]


def _nightstand(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, sy, sz = s
    return [
        _box((0.0, 0.0, sz / 2), (sx / 2, sy / 2, sz / 2), c),
        _box((sx / 2, 0.0, sz * 0.7), (0.005, sy * 0.3, 0.012), _DARK),
    ]


def _lamp(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, _sy, sz = s
    return [
        _cyl((0.0, 0.0, 0.015), sx * 0.35, 0.015, _DARK),
        _cyl((0.0, 0.0, sz * 0.35), 0.012, sz * 0.3, _METAL),
        _cyl((0.0, 0.0, sz * 0.8), sx / 2, sz * 0.2, c),
    ]


def _wardrobe(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, sy, sz = s
    return [
        _box((0.0, 0.0, sz / 2), (sx / 2, sy / 2, sz / 2), c),
        _box((sx / 2, 0.0, sz / 2), (0.004, 0.004, sz / 2 - 0.05), _DARK),
        _box((sx / 2 + 0.01, 0.06, sz * 0.5), (0.01, 0.012, 0.15), _METAL),
        _box((sx / 2 + 0.01, -0.06, sz * 0.5), (0.01, 0.012, 0.15), _METAL),
    ]


def _pillow(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, sy, sz = s
    return [_box((0.0, 0.0, sz / 2), (sx / 2, sy / 2, sz / 2), c)]


def _sofa(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, sy, sz = s
    arm = 0.15
    return [
        _box((0.05, 0.0, 0.225), (sx / 2 - 0.05, sy / 2 - arm, 0.225), c),
        _box((-sx / 2 + 0.1, 0.0, sz / 2), (0.1, sy / 2 - arm, sz / 2), c),
        _box((0.0, sy / 2 - arm / 2, 0.3), (sx / 2, arm / 2, 0.3), c),
        _box((0.0, -sy / 2 + arm / 2, 0.3), (sx / 2, arm / 2, 0.3), c),
    ]


def _tv(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, sy, sz = s
    return [
        _box((0.0, 0.0, 0.01), (sx / 2, sy * 0.15, 0.01), c),
        _box((0.0, 0.0, 0.05), (0.015, 0.03, 0.04), c),
        _box((0.0, 0.0, 0.09 + (sz - 0.09) / 2), (0.025, sy / 2, (sz - 0.09) / 2), c),
        _box((0.026, 0.0, 0.09 + (sz - 0.09) / 2), (0.001, sy / 2 - 0.02, (sz - 0.13) / 2),
             _DARK),
    ]


def _table(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, sy, sz = s
    top = _box((0.0, 0.0, sz - 0.02), (sx / 2, sy / 2, 0.02), c)
    return [top, *_legs(sx, sy, sz - 0.04, 0.03, _WOOD)]


def _remote(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, sy, sz = s
    return [
        _box((0.0, 0.0, sz / 2), (sx / 2, sy / 2, sz / 2), c),
        _box((sx * 0.3, 0.0, sz), (0.01, 0.008, 0.002), (0.8, 0.1, 0.1)),
    ]


def _armchair(s: Vec3, c: Vec3) -> list[LocalPart]:
    return _sofa(s, c)


def _plant(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, _sy, sz = s
    return [
        _cyl((0.0, 0.0, 0.18), sx * 0.32, 0.18, c),
        _cyl((0.0, 0.0, 0.36 + (sz - 0.36) / 2), sx / 2, (sz - 0.36) / 2, (0.16, 0.45, 0.16)),
    ]


def _bookshelf(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, sy, sz = s
    t = 0.02
    parts = [
        _box((-sx / 2 + t / 2, 0.0, sz / 2), (t / 2, sy / 2, sz / 2), c),
        _box((0.0, sy / 2 - t, sz / 2), (sx / 2, t, sz / 2), c),
        _box((0.0, -sy / 2 + t, sz / 2), (sx / 2, t, sz / 2), c),
    ]
    n = 4
    spines = ((0.7, 0.2, 0.2), (0.2, 0.4, 0.7), (0.9, 0.8, 0.3), (0.3, 0.6, 0.3))
    for k in range(n + 1):
        z = t + k * (sz - 2 * t) / n
        parts.append(_box((0.0, 0.0, z), (sx / 2, sy / 2 - 2 * t, t), c))
        if k < n:
            parts.append(_box((0.0, 0.0, z + 0.13), (sx / 2 - 0.05, sy / 2 - 0.08, 0.11),
                              spines[k % len(spines)]))
    return parts


def _book(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, sy, sz = s
    return [
        _box((0.0, 0.0, sz / 2), (sx / 2, sy / 2, sz / 2), c),
        _box((0.003, 0.0, sz / 2), (sx / 2, sy / 2 - 0.006, sz / 2 - 0.004), _PORCELAIN),
    ]


def _desk(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, sy, sz = s
    return [
        _box((0.0, 0.0, sz - 0.02), (sx / 2, sy / 2, 0.02), c),
        _box((0.0, sy / 2 - 0.02, (sz - 0.04) / 2), (sx / 2 - 0.02, 0.02, (sz - 0.04) / 2), c),
        _box((0.0, -sy / 2 + 0.02, (sz - 0.04) / 2), (sx / 2 - 0.02, 0.02, (sz - 0.04) / 2), c),
    ]


def _chair(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, sy, sz = s
    seat = 0.46
    return [
        _box((0.0, 0.0, seat - 0.025), (sx / 2, sy / 2, 0.025), c),
        _box((-sx / 2 + 0.025, 0.0, seat + (sz - seat) / 2), (0.025, sy / 2, (sz - seat) / 2), c),
        *_legs(sx, sy, seat - 0.05, 0.02, _DARK),
    ]


def _monitor(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, sy, sz = s
    return [
        _box((-0.02, 0.0, 0.01), (sx * 0.4, sy * 0.2, 0.01), c),
        _box((-0.03, 0.0, 0.1), (0.015, 0.02, 0.09), c),
        _box((0.0, 0.0, 0.12 + (sz - 0.12) / 2), (0.02, sy / 2, (sz - 0.12) / 2), c),
        _box((0.021, 0.0, 0.12 + (sz - 0.12) / 2), (0.001, sy / 2 - 0.015, (sz - 0.15) / 2),
             _DARK),
    ]


def _laptop(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, sy, sz = s
    return [
        _box((0.0, 0.0, 0.01), (sx / 2, sy / 2, 0.01), c),
        _box((-sx / 2 + 0.01, 0.0, sz / 2), (0.01, sy / 2, sz / 2), c),
        _box((-sx / 2 + 0.021, 0.0, sz / 2 + 0.01), (0.001, sy / 2 - 0.015, sz / 2 - 0.025),
             _DARK),
    ]


def _vase(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, _sy, sz = s
    return [
        _cyl((0.0, 0.0, sz * 0.35), sx / 2, sz * 0.35, c),
        _cyl((0.0, 0.0, sz * 0.85), sx * 0.25, sz * 0.15, c),
    ]


def _trash(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, _sy, sz = s
    return [
        _cyl((0.0, 0.0, sz / 2 - 0.01), sx / 2 - 0.01, sz / 2 - 0.01, c),
        _cyl((0.0, 0.0, sz - 0.01), sx / 2, 0.01, _DARK),
    ]


def _bench(s: Vec3, c: Vec3) -> list[LocalPart]:
    sx, sy, sz = s
    return [_box((0.0, 0.0, sz - 0.03), (sx / 2, sy / 2, 0.03), c)] + [
        _box((0.0, j * (sy / 2 - 0.05), (sz - 0.06) / 2), (sx / 2 - 0.03, 0.03, (sz - 0.06) / 2),
             _DARK)
        for j in (-1, 1)
    ]


_SOFT = ("grey", "blue", "red", "green", "brown", "beige")
_WOODS = ("brown", "white", "black", "beige")

SPECS: dict[str, CategorySpec] = {
    s.name: s
    for s in (
        CategorySpec("toilet", (0.68, 0.4, 0.78), ("white",), _toilet),
        CategorySpec("sink", (0.5, 0.6, 0.95), ("white", "grey", "brown"), _sink),
        CategorySpec("shower", (0.9, 0.9, 2.1), ("white", "silver", "blue"), _shower),
        CategorySpec("towel", (0.05, 0.5, 0.6), ("white", "blue", "yellow", "pink", "green"),
                     _towel, mount_z=0.8),
        CategorySpec("bathtub", (0.75, 1.6, 0.55), ("white", "beige"), _bathtub),
        CategorySpec("mirror", (0.03, 0.55, 0.7), ("silver", "white", "black"), _mirror,
                     mount_z=1.3),
        CategorySpec("fridge", (0.65, 0.7, 1.8), ("white", "silver", "black", "red"),
                     _fridge),
        CategorySpec("oven", (0.6, 0.6, 0.9), ("white", "black", "silver"), _oven,
                     (-0.28, 0.25, -0.28, 0.28, 0.9)),
        CategorySpec("microwave", (0.35, 0.5, 0.3), ("white", "black", "silver"), _microwave),
        CategorySpec("kettle", (0.2, 0.2, 0.25), ("white", "black", "red", "silver"),
                     _kettle),
        CategorySpec("cup", (0.09, 0.09, 0.1),
                     ("white", "red", "blue", "yellow", "green", "black"), _cup),
        CategorySpec("cabinet", (0.55, 1.0, 0.9), (*_WOODS, "grey"), _cabinet,
                     (-0.25, 0.25, -0.48, 0.48, 0.9)),
        CategorySpec("bed", (2.0, 1.5, 0.55), ("white", "blue", "beige", "grey", "pink"),
                     _bed, (-0.9, 0.95, -0.7, 0.7, 0.55)),
        CategorySpec("nightstand", (0.4, 0.45, 0.55), _WOODS, _nightstand,
                     (-0.18, 0.18, -0.2, 0.2, 0.55)),
        CategorySpec("lamp", (0.25, 0.25, 0.45), ("white", "yellow", "beige", "red"), _lamp),
        CategorySpec("wardrobe", (0.6, 1.2, 2.0), _WOODS, _wardrobe),
        CategorySpec("pillow", (0.35, 0.6, 0.12), ("white", "blue", "yellow", "pink", "grey"),
                     _pillow),
        CategorySpec("sofa", (0.9, 2.0, 0.85), _SOFT, _sofa, (-0.2, 0.42, -0.83, 0.83, 0.45)),
        CategorySpec("tv", (0.2, 1.0, 0.62), ("black",), _tv),
        CategorySpec("coffee table", (0.6, 1.0, 0.45), (*_WOODS, "grey"), _table,
                     (-0.28, 0.28, -0.48, 0.48, 0.45)),
        CategorySpec("remote control", (0.18, 0.05, 0.025), ("black", "grey", "silver"),
                     _remote),
        CategorySpec("armchair", (0.85, 0.85, 0.85), _SOFT, _armchair,
                     (-0.2, 0.4, -0.25, 0.25, 0.45)),
        CategorySpec("potted plant", (0.45, 0.45, 1.0), ("brown", "white", "grey", "orange"),
                     _plant),
        CategorySpec("bookshelf", (0.35, 0.9, 1.8), _WOODS, _bookshelf,
                     (-0.15, 0.15, -0.4, 0.4, 1.8)),
        CategorySpec("book", (0.22, 0.16, 0.04),
                     ("red", "blue", "green", "yellow", "black", "orange", "purple"), _book),
        CategorySpec("desk", (0.7, 1.3, 0.75), (*_WOODS, "grey"), _desk,
                     (-0.33, 0.33, -0.63, 0.63, 0.75)),
        CategorySpec("chair", (0.5, 0.5, 0.9), (*_SOFT, "black"), _chair),
        CategorySpec("monitor", (0.2, 0.55, 0.45), ("black", "silver", "white"), _monitor),
        CategorySpec("laptop", (0.25, 0.35, 0.22), ("silver", "black", "grey"), _laptop),
        CategorySpec("dining table", (0.9, 1.6, 0.75), _WOODS, _table,
                     (-0.43, 0.43, -0.78, 0.78, 0.75)),
        CategorySpec("vase", (0.15, 0.15, 0.3), ("blue", "white", "red", "green", "purple"),
                     _vase),
        CategorySpec("trash can", (0.3, 0.3, 0.45), ("grey", "black", "blue", "green"),
                     _trash),
        CategorySpec("bench", (0.45, 1.4, 0.45), (*_WOODS, "green"), _bench),
    )
}


def build_parts(
    category: str, origin: Vec3, yaw: float, color_rgb: Vec3, size: Vec3 | None = None
) -> tuple[Part, ...]:
    """World-frame parts of a ``category`` object whose bottom centre is at ``origin``."""
    spec = SPECS[category]
    c, s = math.cos(yaw), math.sin(yaw)
    parts = []
    for shape, (lx, ly, lz), half, rgb in spec.builder(size or spec.size, color_rgb):
        center = (origin[0] + c * lx - s * ly, origin[1] + s * lx + c * ly, origin[2] + lz)
        rgba: Rgba = (rgb[0], rgb[1], rgb[2], 1.0)
        parts.append(Part(shape, _round3(center), _round3(half), yaw, rgba))
    return tuple(parts)


def pick_color(category: str, rng: np.random.Generator) -> tuple[str, Vec3]:
    """A named colour variant of ``category`` and its RGB with a small seeded jitter."""
    names = SPECS[category].colors
    name = names[int(rng.integers(len(names)))]
    jitter = rng.uniform(-0.04, 0.04, size=3)
    base = COLORS[name]
    rgb = tuple(round(float(np.clip(base[i] + jitter[i], 0.0, 1.0)), 4) for i in range(3))
    return name, rgb  # type: ignore[return-value]


def _round3(v: tuple[float, float, float]) -> Vec3:
    """Rounded to 0.1 mm so the JSON is short and platform-stable."""
    return (round(v[0], 4), round(v[1], 4), round(v[2], 4))


def local_bounds(category: str, size: Vec3 | None = None) -> tuple[Vec3, Vec3]:
    """(lo, hi) corners of the local-frame bounding box of a category's parts."""
    spec = SPECS[category]
    lo = [math.inf] * 3
    hi = [-math.inf] * 3
    for _, center, half, _ in spec.builder(size or spec.size, (0.0, 0.0, 0.0)):
        for i in range(3):
            lo[i] = min(lo[i], center[i] - half[i])
            hi[i] = max(hi[i], center[i] + half[i])
    return (lo[0], lo[1], lo[2]), (hi[0], hi[1], hi[2])
