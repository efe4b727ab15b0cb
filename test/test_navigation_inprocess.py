"""The whole navigation core against the simulator, in process (small world, 160 x 120)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from oval_ros.benchmark.inprocess import InProcessSystem, SystemConfig
from oval_ros.detections import Detection
from oval_ros.geometry import CameraIntrinsics, camera_pose_matrix
from oval_ros.memory.store import MemoryStore
from oval_ros.navigation.agent import AgentConfig
from oval_ros.navigation.lifelong import LifelongConfig
from oval_ros.navigation.percept import EndReason, TargetKind
from sim_bridge.ground_truth import is_success
from sim_bridge.simulator import SimConfig
from sim_bridge.world_generator import small_world

SIM = SimConfig(width=160, height=120)
CFG = SystemConfig(sim=SIM, agent=AgentConfig(max_steps=300))
# Verification on (off by default: it did not pay in the benchmark, docs/method.md).
VERIFIED = SystemConfig(sim=SIM, agent=AgentConfig(max_steps=300, use_verification=True))
WORLD = small_world()
KITCHEN = (1.0, 1.0, 0.0)  # the potted plant (living room corner) is hidden from here
LIVING = (4.5, 1.0, math.pi)


def plant_entry(memory: MemoryStore, label: str, robot: tuple[float, float, float],
                depth_m: float, box: tuple[int, int, int, int]) -> int:
    """Insert one detection seen from ``robot`` on a flat synthetic depth frame."""
    k = CameraIntrinsics.from_hfov(SIM.width, SIM.height, math.radians(SIM.hfov_deg))
    depth = np.full((SIM.height, SIM.width), depth_m, np.float32)
    rgb = np.zeros((SIM.height, SIM.width, 3), np.uint8)
    t = camera_pose_matrix(robot[0], robot[1], robot[2], SIM.camera_height, 0.0)
    out = memory.insert_detections(rgb, depth, k, t, [Detection(label, 0.8, box)], 0.0)
    assert out[0].entry_id is not None
    return out[0].entry_id


@pytest.mark.parametrize("verified", [True, False])
def test_visible_object_is_found_from_memory_after_the_look_around(verified: bool) -> None:
    with InProcessSystem(WORLD, VERIFIED if verified else CFG, seed=3) as system:
        r = system.run_episode("fridge", "g", LIVING)
    reason = EndReason.VERIFIED if verified else EndReason.ARRIVED
    assert r.success and r.outcome.stopped and r.outcome.reason is reason
    assert r.outcome.frontiers_tried == 0 and r.outcome.candidates_tried == 0
    target = r.outcome.final_target
    assert target is not None and target.kind is TargetKind.CANDIDATE
    assert (target.score is not None and target.score >= CFG.agent.verification.threshold
            if verified else target.score is None)
    assert r.steps == len(r.actions) < 80
    assert r.trajectory[0] == LIVING[:2] and len(r.trajectory) == r.steps  # STOP: no move
    assert 0.0 < r.spl <= 1.0 and r.path_length >= r.shortest - 0.5


def test_object_in_another_room_is_found_through_a_frontier() -> None:
    with InProcessSystem(WORLD, CFG, seed=3) as system:
        r = system.run_episode("potted plant", "g", KITCHEN)
    assert r.success and r.outcome.frontiers_tried >= 1 and not r.outcome.memory_used
    x, y = r.trajectory[-1]
    assert WORLD.room_at(x, y, 0).room_type == "living_room"  # type: ignore[union-attr]


def test_fake_entry_fails_verification_and_loses_its_goal_evidence() -> None:
    cfg = SystemConfig(sim=SIM, agent=AgentConfig(max_steps=60, use_verification=True))
    with InProcessSystem(WORLD, cfg, seed=3) as system:
        system.lifelong.begin_goal("g")
        # A toilet "seen" 1.2 m ahead, off-centre: there is no toilet in this flat.
        fake = plant_entry(system.memory, "toilet", KITCHEN, 1.2, (100, 50, 120, 70))
        confidence = system.memory.get(fake).confidence  # type: ignore[union-attr]
        assert 0.0 < confidence < 0.8  # S = 0.5 C < 0.4 without a sighting
        r = system.run_episode("toilet", "g", KITCHEN)
        rejected = system.memory.get(fake)
        assert rejected is not None and "toilet" not in rejected.labels
        assert rejected.rejections == 1 and system.memory.query("toilet").entries == []
        assert (fake, "toilet") in system.lifelong.tried_candidates
    assert not r.outcome.stopped and not r.success
    assert r.outcome.candidates_tried == 1
    check = r.verifications[0]
    assert check.phi == 0.0 and check.score == pytest.approx(0.5 * confidence)
    assert not check.passed


def test_second_goal_seen_while_searching_the_first_is_faster_from_memory() -> None:
    with InProcessSystem(WORLD, CFG, seed=3) as system:
        first = system.run_episode("fridge", "g", LIVING)
        pose = system.sim.pose
        second = system.run_episode("potted plant", "g")
    assert first.success and second.success and second.outcome.memory_used
    assert second.outcome.frontiers_tried == 0
    with InProcessSystem(WORLD, CFG, seed=3) as system:
        fresh = system.run_episode("potted plant", "h", (pose.x, pose.y, pose.yaw))
    assert fresh.trajectory[0] == second.trajectory[0]
    assert fresh.success and not fresh.outcome.memory_used
    assert second.steps < fresh.steps


def test_same_seed_gives_identical_actions() -> None:
    runs = []
    for _ in range(2):
        with InProcessSystem(WORLD, CFG, seed=5) as system:
            runs.append(system.run_group(["potted plant", "cup"], "g", KITCHEN))
    for a, b in zip(*runs, strict=True):
        assert a.actions == b.actions and a.trajectory == b.trajectory
        assert a.outcome == b.outcome
    assert len(runs[0][0].actions) > 20


def test_reset_between_goals_empties_memory_and_map() -> None:
    cfg = SystemConfig(sim=SIM, agent=AgentConfig(max_steps=300),
                       lifelong=LifelongConfig(reset_between_goals=True))
    with InProcessSystem(WORLD, cfg, seed=3) as system:
        first = system.run_episode("fridge", "g", LIVING)
        assert first.success and system.memory.entries()
        assert system.omap.explored.any()
        system.lifelong.tried_candidates.add(99)
        assert system.lifelong.begin_goal("g")  # same group, yet a reset
        assert system.memory.entries() == [] and not system.omap.explored.any()
        assert not system.lifelong.tried_candidates and len(system.lifelong.tried_frontiers) == 0
        second = system.run_episode("potted plant", "g")
    assert not second.outcome.memory_used


def test_stop_position_is_judged_by_ground_truth() -> None:
    with InProcessSystem(WORLD, CFG, seed=3) as system:
        r = system.run_episode("sofa", "g", KITCHEN)
        pose = system.sim.pose
    assert r.success == is_success(WORLD, "sofa", 0, pose.x, pose.y)
    assert r.success


def test_a_wording_and_its_category_give_the_same_run() -> None:
    """"the couch, please" resolves once to "sofa": query, o_s and verification all see the
    canonical goal, so the run is the one of the category name, step for step."""
    runs = []
    for goal in ("sofa", "the couch, please"):
        with InProcessSystem(WORLD, SystemConfig(sim=SIM, agent=AgentConfig(max_steps=80)),
                             seed=3) as system:
            runs.append(system.run_episode(goal, "g", KITCHEN))
    a, b = runs
    assert a.actions == b.actions and a.trajectory == b.trajectory
    assert a.outcome.stopped and b.outcome.stopped
    with pytest.raises(ValueError, match="nothing to search for"):
        with InProcessSystem(WORLD, CFG, seed=3) as system:
            system.run_episode("please find the", "g", KITCHEN)
