"""Resets do not accumulate worlds: the ground-truth cache holds at most its bound of worlds,
pybullet holds only the current world's bodies, and an evicted world renders the same again
(issue 27: the simulator's RSS grew with every reset into a new world)."""

from __future__ import annotations

import numpy as np
import pybullet as p

from sim_bridge.ground_truth import GROUND_TRUTH_CACHE_WORLDS, cached_worlds, floor_ground_truth
from sim_bridge.session import SimSession
from sim_bridge.simulator import SimConfig, Simulator
from sim_bridge.world import SEG_NONE
from sim_bridge.world_generator import generate_world


def scene_bodies(sim: Simulator) -> set[int]:
    """Body ids the Simulator built: every segmented body plus the collision robot."""
    lut = sim.scene.seg_lut
    return {int(uid) - 1 for uid in np.flatnonzero(lut != SEG_NONE)} | {sim.scene.robot}


def client_bodies(client: int) -> set[int]:
    """Body ids pybullet holds in ``client``."""
    return {p.getBodyUniqueId(i, physicsClientId=client)
            for i in range(p.getNumBodies(physicsClientId=client))}


def test_floor_ground_truth_keeps_only_the_most_recent_worlds() -> None:
    worlds = [generate_world(seed) for seed in (21, 22, 23)]
    first = {f.index: floor_ground_truth(worlds[0], f.index) for f in worlds[0].floors}
    for world in worlds[1:]:
        for level in world.floors:
            gt = floor_ground_truth(world, level.index)
            assert floor_ground_truth(world, level.index) is gt  # cached while recent
    held = cached_worlds()
    assert len(held) == GROUND_TRUTH_CACHE_WORLDS
    assert held == tuple(w.content_hash() for w in worlds[-GROUND_TRUTH_CACHE_WORLDS:])
    again = floor_ground_truth(worlds[0], 0)  # evicted: rebuilt, the same grid
    assert again is not first[0]
    np.testing.assert_array_equal(again.grid.free, first[0].grid.free)


def test_resets_into_new_worlds_hold_only_the_current_world() -> None:
    session = SimSession(SimConfig(width=64, height=48), 0.25)
    seeds = [1000, 1001, 1002, 1003]
    clients: set[int] = set()
    hashes: list[str] = []
    first_frame = first_eval = None
    for seed in seeds:
        session.reset_world(seed, 0, None)
        sim = session.sim
        assert sim is not None
        clients.add(sim.scene.client)
        hashes.append(session.world.content_hash())
        category = session.world.objects[0].category
        if first_frame is None:
            first_frame, first_eval = session.observe(), session.evaluate_stop(category)
        # Every earlier world's client is gone; the loaded one holds exactly its scene.
        assert {c for c in clients if p.isConnected(c)} == {sim.scene.client}
        assert client_bodies(sim.scene.client) == scene_bodies(sim)
        held = cached_worlds()
        assert len(held) <= GROUND_TRUTH_CACHE_WORLDS and held[-1] == hashes[-1]
    assert cached_worlds() == tuple(hashes[-GROUND_TRUTH_CACHE_WORLDS:])
    # Back to the first world, long evicted: the same seeded start, frame and ground truth.
    session.reset_world(seeds[0], 0, None)
    assert first_frame is not None and first_eval is not None
    frame = session.observe()
    np.testing.assert_array_equal(frame.rgb, first_frame.rgb)
    np.testing.assert_array_equal(frame.depth, first_frame.depth)
    np.testing.assert_array_equal(frame.seg, first_frame.seg)
    assert frame.pose == first_frame.pose
    assert session.evaluate_stop(session.world.objects[0].category) == first_eval
    assert session.sim is not None
    session.sim.close()
