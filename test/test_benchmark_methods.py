"""Each method configuration really switches off what it says."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from oval_ros.benchmark.episode import (
    BenchSystem,
    ClosedSetLabeller,
    GoalOnlySynonyms,
    RunSettings,
)
from oval_ros.benchmark.methods import (
    CLOSED_VOCABULARY,
    METHODS,
    MethodConfig,
    apply_overrides,
    method_config,
    set_path,
)
from oval_ros.goals.synonyms import SynonymProvider
from oval_ros.mapping.frontiers import Frontier
from oval_ros.mapping.scoring import nearest_frontier
from oval_ros.memory.matching import AssociationMode
from oval_ros.navigation import agent as agent_module
from oval_ros.navigation.agent import AgentConfig, FrontierPolicy
from sim_bridge.episodes import Episode, generate_objectnav_episodes
from sim_bridge.labeller import InstanceInfo, LabellerConfig, load_vocabulary
from sim_bridge.world import World
from sim_bridge.world_generator import generate_world

BASE = RunSettings(max_steps=40).base_config()


def test_overrides_set_nested_fields() -> None:
    vlfm = method_config("vlfm-like", BASE)
    assert vlfm.system.lifelong.reset_between_goals is True
    assert vlfm.system.agent.scoring.use_semantic is False
    assert vlfm.system.agent.scoring.use_distance is True
    assert vlfm.system.agent.max_steps == 40  # the base survives
    assert method_config("oval", BASE) == BASE
    near = method_config("nearest-frontier", BASE)
    assert near.system.agent.frontier_policy is FrontierPolicy.NEAREST
    assert method_config("no-verification", BASE).system.agent.use_verification is False
    assert BASE.system.agent.verification.min_phi == 0.2
    assert method_config("no-sighting-gate", BASE).system.agent.verification.min_phi == 0.0
    for name, term in (("no-distance", "use_distance"), ("no-semantic", "use_semantic"),
                       ("no-footprint", "use_footprint")):
        scoring = method_config(name, BASE).system.agent.scoring
        assert getattr(scoring, term) is False
        assert sum([scoring.use_distance, scoring.use_semantic, scoring.use_footprint]) == 2
    goat = method_config("goat-like", BASE)
    assert goat.bench.closed_vocabulary == CLOSED_VOCABULARY and not goat.bench.use_synonyms
    assert method_config("no-memory", BASE).bench.reset_memory_each_goal is True
    paper = method_config("paper-memory", BASE).system.memory.association
    assert paper.mode is AssociationMode.PAPER
    assert BASE.system.memory.association.mode is AssociationMode.INSTANCE
    agent = BASE.system.agent
    assert agent.search_unsearched and not agent.verification.phi_at_candidate
    assert agent.reapproach_attempts == 0  # both measured, neither paid: off by default
    assert not method_config("no-searched-area", BASE).system.agent.search_unsearched
    assert method_config("phi-at-candidate", BASE).system.agent.verification.phi_at_candidate
    assert method_config("reapproach", BASE).system.agent.reapproach_attempts == 1
    with pytest.raises(ValueError, match="no field"):
        set_path(MethodConfig(), "system.agent.no_such_switch", 1)
    with pytest.raises(ValueError, match="unknown method"):
        method_config("random", BASE)
    assert apply_overrides(BASE, {}) is BASE
    assert agent.verification.approach_frames == 0
    assert method_config("approach-evidence", BASE).system.agent.verification.approach_frames == 30
    assert len(METHODS) == 16


def test_the_base_has_every_component_on_and_oval_default_is_the_nodes_defaults() -> None:
    agent = BASE.system.agent
    assert agent.use_verification and agent.frontier_policy is FrontierPolicy.SCORE
    assert agent.verification.min_phi == 0.2
    default = method_config("oval-default", BASE).system.agent
    assert default == dataclasses.replace(AgentConfig(), max_steps=BASE.system.agent.max_steps)


def test_closed_set_labeller_drops_open_vocabulary_labels() -> None:
    vocab = load_vocabulary()
    seg = np.full((60, 80), -2, np.int32)
    seg[20:45, 25:60] = 7
    depth = np.full((60, 80), 1.5, np.float32)
    tv = {7: InstanceInfo("tv", "black")}
    plain = LabellerConfig(noise_scale=0.0, canonical_rate=1.0, adjective_rate=0.0)
    kept = ClosedSetLabeller(vocab, plain, 1, CLOSED_VOCABULARY).label(seg, depth, tv, 1)
    assert [d.label for d in kept] == ["tv"]
    varied = LabellerConfig(noise_scale=0.0, canonical_rate=0.0, adjective_rate=0.0)
    closed = ClosedSetLabeller(vocab, varied, 1, CLOSED_VOCABULARY)
    open_labels = {d.label for k in range(40) for d in super(ClosedSetLabeller, closed).label(
        seg, depth, tv, k)}
    assert "flat screen tv" in open_labels
    assert all(closed.label(seg, depth, tv, k) == [] for k in range(40))


def test_goat_like_queries_without_synonyms() -> None:
    assert "couch" in SynonymProvider().expand("sofa").synonyms
    assert GoalOnlySynonyms().expand("Sofas").synonyms == ()
    assert GoalOnlySynonyms().expand("Sofas").goal == "sofa"


@pytest.fixture(scope="module")
def world_and_episodes() -> tuple[World, list[Episode]]:
    world = generate_world(11)
    eps = [e for e in generate_objectnav_episodes(world, 6, 2) if e.floor == 0][:2]
    return world, eps


def memory_sizes_at_goal_starts(method: str, world: World, eps: list[Episode]
                                ) -> list[tuple[int, int]]:
    """(memory entries, explored map cells) when a goal's first frame reaches the map."""
    config = method_config(method, RunSettings(max_steps=25).base_config())
    seen: list[tuple[int, int]] = []
    system = BenchSystem(world, config, seed=1)
    with system:
        original = system.omap.integrate

        def spy(*args: Any, **kwargs: Any) -> Any:
            if system._frame == 1:  # the first frame of a goal (counted after observe)
                seen.append((len(system.memory.entries()), int(system.omap.explored.sum())))
            return original(*args, **kwargs)

        system.omap.integrate = spy  # type: ignore[method-assign]
        e0, e1 = eps
        system.run_episode(e0.goal_category, "g", (e0.start_xyz[0], e0.start_xyz[1],
                                                   e0.start_yaw), e0.floor)
        system.run_episode(e1.goal_category, "g")
    return seen


def test_vlfm_like_starts_each_goal_with_empty_memory(
        world_and_episodes: tuple[World, list[Episode]]) -> None:
    world, eps = world_and_episodes
    (oval0, oval1) = memory_sizes_at_goal_starts("oval", world, eps)
    (vlfm0, vlfm1) = memory_sizes_at_goal_starts("vlfm-like", world, eps)
    (nomem0, nomem1) = memory_sizes_at_goal_starts("no-memory", world, eps)
    assert oval0[0] == 0 and oval1[0] > 0 and oval1[1] > 0  # oval carries both over
    assert vlfm1 == (0, 0)  # vlfm-like: empty memory and empty map
    assert nomem1[0] == 0 and nomem1[1] > 0  # no-memory: empty memory, map kept
    assert vlfm0 == oval0 == nomem0


def test_nearest_frontier_policy_uses_nearest(
        world_and_episodes: tuple[World, list[Episode]], monkeypatch: pytest.MonkeyPatch
) -> None:
    cells = np.zeros((0, 2), np.int64)
    far, near = Frontier(0, (5.0, 0.0), 30, cells), Frontier(1, (1.0, 1.0), 10, cells)
    assert nearest_frontier([far, near], (0.0, 0.0)) is near
    assert nearest_frontier([far, near], (0.0, 0.0), [2.0, 3.0]) is far  # by path length
    world, eps = world_and_episodes
    calls: dict[str, int] = {"nearest": 0, "score": 0}
    real_nearest, real_choose = agent_module.nearest_frontier, agent_module.choose_frontier

    def spy_nearest(*a: Any, **k: Any) -> Any:
        calls["nearest"] += 1
        return real_nearest(*a, **k)

    def spy_choose(*a: Any, **k: Any) -> Any:
        calls["score"] += 1
        return real_choose(*a, **k)

    monkeypatch.setattr(agent_module, "nearest_frontier", spy_nearest)
    monkeypatch.setattr(agent_module, "choose_frontier", spy_choose)
    e0 = eps[0]
    start = (e0.start_xyz[0], e0.start_xyz[1], e0.start_yaw)
    for method in ("nearest-frontier", "oval"):
        config = method_config(method, RunSettings(max_steps=20).base_config())
        with BenchSystem(world, config, seed=1) as system:
            system.run_episode(e0.goal_category, "g", start, e0.floor)
        if method == "nearest-frontier":
            assert calls["nearest"] >= 1 and calls["score"] == 0
    assert calls["score"] >= 1
