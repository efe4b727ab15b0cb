"""The obstacle map of a simulator world after a look-around, against its ground truth."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from oval_ros.actions import Action
from oval_ros.mapping.obstacle_map import ObstacleMap
from sim_bridge.ground_truth import free_space_grid
from sim_bridge.session import default_start
from sim_bridge.simulator import SimConfig, Simulator
from sim_bridge.world_generator import small_world


def test_look_around_matches_ground_truth_obstacles() -> None:
    world = small_world()
    omap = ObstacleMap()
    with Simulator(world, SimConfig(width=320, height=240)) as sim:
        sim.reset(*default_start(world, 0, 0), floor=0)
        for _ in range(12):
            obs = sim.observe()
            omap.integrate(obs.depth, obs.intrinsics, obs.T_map_optical, 0.0)
            sim.step(Action.TURN_LEFT)
    # Ground truth: cells whose centre lies inside a wall or object footprint that reaches
    # into the obstacle height band (inflated by half a cell only), on the same lattice.
    band = (omap.config.obstacle_min_height, omap.config.obstacle_max_height)
    truth = free_space_grid(world, 0, 0.05, robot_radius=0.025, height_band=band)
    xs, ys = truth.cell_centres()
    rows, cols = omap.world_to_index(np.stack([xs.ravel(), ys.ravel()], axis=1))
    inside = (rows >= 0) & (rows < omap.obstacle.shape[0]) & (cols >= 0) & (
        cols < omap.obstacle.shape[1])
    ours = np.zeros(xs.size, bool)
    seen = np.zeros(xs.size, bool)
    ours[inside] = omap.obstacle[rows[inside], cols[inside]]
    seen[inside] = omap.explored[rows[inside], cols[inside]]
    ours, seen = ours.reshape(xs.shape), seen.reshape(xs.shape)
    gt_obstacle = ~truth.free
    # A surface lies on a cell boundary half the time: match within one cell.
    near_gt = ndimage.binary_dilation(gt_obstacle)
    near_ours = ndimage.binary_dilation(ours)
    # Ground-truth obstacle cells the camera saw: those the explored area touches.
    visible_gt = gt_obstacle & ndimage.binary_dilation(seen)
    matched = (ours & near_gt).sum()
    missed = (visible_gt & ~near_ours).sum()
    precision = matched / ours.sum()
    recall = 1.0 - missed / visible_gt.sum()
    iou = matched / (ours.sum() + missed)
    print(f"obstacle cells {ours.sum()}, precision {precision:.3f}, recall {recall:.3f}, "
          f"tolerant IoU {iou:.3f}")
    assert ours.sum() > 200 and seen.sum() > 2000
    assert precision >= 0.95, precision
    assert recall >= 0.9, recall
    assert iou >= 0.9, iou
