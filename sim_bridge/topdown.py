"""A top-down picture of one level of a World, optionally with a trajectory (Pillow)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from PIL import Image, ImageDraw

from sim_bridge.world import ObjectInstance, World, part_aabb


@dataclass(frozen=True)
class TopdownConfig:
    """Picture scale and margins."""

    pixels_per_metre: float = 60.0
    margin_m: float = 0.5
    wall_rgb: tuple[int, int, int] = (40, 40, 40)
    trajectory_rgb: tuple[int, int, int] = (220, 30, 30)
    labels: bool = True


@dataclass(frozen=True)
class Marker:
    """An extra labelled dot (x, y in metres)."""

    x: float
    y: float
    label: str = ""
    rgb: tuple[int, int, int] = (30, 90, 220)


def _rgb255(c: Sequence[float]) -> tuple[int, int, int]:
    return (round(255 * c[0]), round(255 * c[1]), round(255 * c[2]))


def _footprint(obj: ObjectInstance) -> list[tuple[float, float]]:
    """Corners of the object's rotated bounding rectangle on the ground."""
    c, s = math.cos(obj.yaw), math.sin(obj.yaw)
    hx, hy = obj.size[0] / 2, obj.size[1] / 2
    x, y = obj.position[0], obj.position[1]
    return [(x + c * a - s * b, y + s * a + c * b) for a, b in
            ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))]


def pixel_mapping(
    world: World, floor: int, config: TopdownConfig | None = None
) -> tuple[tuple[int, int], Callable[[float, float], tuple[float, float]]]:
    """(image size, map (x, y) -> pixel (u, v)) of a floor's top-down picture."""
    cfg = config or TopdownConfig()
    x0, y0, x1, y1 = world.floor_bounds(floor)
    k, m = cfg.pixels_per_metre, cfg.margin_m
    size = (math.ceil((x1 - x0 + 2 * m) * k), math.ceil((y1 - y0 + 2 * m) * k))

    def px(x: float, y: float) -> tuple[float, float]:
        return ((x - x0 + m) * k, (y1 + m - y) * k)  # image rows grow southwards

    return size, px


def render_topdown(
    world: World,
    floor: int = 0,
    trajectory: Sequence[tuple[float, float]] | None = None,
    markers: Sequence[Marker] = (),
    config: TopdownConfig | None = None,
) -> Image.Image:
    """Rooms (floor colour + type), walls, objects (footprint + category), trajectory."""
    cfg = config or TopdownConfig()
    size, px = pixel_mapping(world, floor, cfg)
    img = Image.new("RGB", size, (255, 255, 255))
    draw = ImageDraw.Draw(img)
    for room in world.rooms:
        if room.floor == floor:
            a, b = px(room.x_min, room.y_max), px(room.x_max, room.y_min)
            draw.rectangle((a, b), fill=_rgb255(room.floor_rgb))
    for wall in world.walls:
        if wall.floor == floor:
            lo, hi = part_aabb(wall.part)
            draw.rectangle((px(lo[0], hi[1]), px(hi[0], lo[1])), fill=cfg.wall_rgb)
    objs = sorted((o for o in world.objects if o.floor == floor),
                  key=lambda o: o.position[2])  # supported objects drawn on top
    for obj in objs:
        draw.polygon([px(*q) for q in _footprint(obj)], fill=_rgb255(obj.color_rgb),
                     outline=(0, 0, 0))
    if cfg.labels:
        for room in world.rooms:
            if room.floor == floor:
                draw.text(px(room.x_min + 0.15, room.y_max - 0.15), room.room_type,
                          fill=(0, 0, 0))
        for obj in objs:
            draw.text(px(obj.position[0], obj.position[1]), obj.category, fill=(0, 0, 0),
                      anchor="mm")
    if trajectory:
        pts = [px(x, y) for x, y in trajectory]
        if len(pts) > 1:
            draw.line(pts, fill=cfg.trajectory_rgb, width=2)
        for (u, v), rgb in ((pts[0], (20, 170, 20)), (pts[-1], cfg.trajectory_rgb)):
            draw.ellipse((u - 5, v - 5, u + 5, v + 5), fill=rgb, outline=(0, 0, 0))
    for mk in markers:
        u, v = px(mk.x, mk.y)
        draw.ellipse((u - 4, v - 4, u + 4, v + 4), fill=mk.rgb)
        if mk.label:
            draw.text((u + 6, v - 6), mk.label, fill=mk.rgb)
    return img
