"""Top-down picture of one goal: what the robot built beside the ground truth (no ROS)."""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw

from oval_ros.mapping.obstacle_map import OccupancyExport
from sim_bridge.topdown import Marker, TopdownConfig, pixel_mapping, render_topdown
from sim_bridge.world import World

_UNKNOWN, _FREE, _OCCUPIED = (150, 150, 150), (255, 255, 255), (20, 20, 20)


def goal_picture(
    world: World,
    floor: int,
    title: str,
    occupancy: OccupancyExport | None,
    trajectory: list[tuple[float, float]],
    frontiers: list[tuple[float, float]],
    entries: list[tuple[float, float, str]],
    target: tuple[float, float] | None,
    config: TopdownConfig | None = None,
) -> Image.Image:
    """Left: the robot's map (unknown grey, free white, obstacles black), its frontiers
    (blue), remembered objects (green, labelled), trajectory and target (red). Right: the
    world's ground truth with the same trajectory and target."""
    cfg = config or TopdownConfig()
    _, px = pixel_mapping(world, floor, cfg)
    k = cfg.pixels_per_metre
    truth_markers = [Marker(*target, "target", (220, 30, 30))] if target else []
    truth = render_topdown(world, floor, trajectory, truth_markers, cfg)
    robot = Image.new("RGB", truth.size, _UNKNOWN)

    if occupancy is not None and occupancy.data.size:
        data = np.asarray(occupancy.data)
        colours = np.empty((*data.shape, 3), np.uint8)
        colours[:] = _UNKNOWN
        colours[data == 0] = _FREE
        colours[data >= 100] = _OCCUPIED
        cells = Image.fromarray(colours[::-1])  # rows grow northwards in the map
        res = occupancy.resolution
        ox, oy = occupancy.origin
        size = (max(1, round(data.shape[1] * res * k)), max(1, round(data.shape[0] * res * k)))
        left, top = px(ox, oy + data.shape[0] * res)
        robot.paste(cells.resize(size, Image.Resampling.NEAREST), (round(left), round(top)))
    draw = ImageDraw.Draw(robot)
    if len(trajectory) > 1:
        draw.line([px(x, y) for x, y in trajectory], fill=cfg.trajectory_rgb, width=2)
    for x, y in frontiers:
        u, v = px(x, y)
        draw.ellipse((u - 4, v - 4, u + 4, v + 4), fill=(30, 110, 240))
    for x, y, label in entries:
        u, v = px(x, y)
        draw.ellipse((u - 3, v - 3, u + 3, v + 3), fill=(20, 160, 60))
        draw.text((u + 4, v - 5), label, fill=(10, 110, 40))
    if target is not None:
        u, v = px(*target)
        draw.ellipse((u - 7, v - 7, u + 7, v + 7), outline=(220, 30, 30), width=3)
    out = Image.new("RGB", (truth.width * 2 + 10, truth.height + 24), (255, 255, 255))
    out.paste(robot, (0, 24))
    out.paste(truth, (truth.width + 10, 24))
    ImageDraw.Draw(out).text((4, 4), title, fill=(0, 0, 0))
    return out
