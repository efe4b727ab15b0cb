"""ObjectNav episodes: the paper's lifelong grouping, determinism, JSON, reachable goals."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from sim_bridge.episodes import (
    Dataset,
    Episode,
    EpisodeConfig,
    generate_dataset,
    generate_objectnav_episodes,
    lifelong_schedule,
    load_dataset,
    load_world,
    make_lifelong_groups,
    save_dataset,
)
from sim_bridge.ground_truth import floor_ground_truth, is_success, shortest_path_length
from sim_bridge.world_generator import generate_world, small_world


def ep(eid: str, scene: str, z: float, floor: int = 0) -> Episode:
    return Episode(eid, scene, 0, floor, z, (1.0, 2.0, z), 0.0, "cup", 3.0)


def test_grouping_by_scene_then_height() -> None:
    episodes = [
        ep("a1", "A", 0.0),
        ep("a2", "A", 4.0, floor=1),
        ep("b1", "B", 0.3),
        ep("a3", "A", 0.3, floor=7),  # floor index disagrees: the height decides
        ep("b2", "B", 4.0),
        ep("a4", "A", 0.0),
        ep("a5", "A", 4.2, floor=0),
    ]
    groups = make_lifelong_groups(episodes)
    summary = [(g.scene, g.floor_z, [e.episode_id for e in g.episodes]) for g in groups]
    assert summary == [
        ("A", 0.0, ["a1", "a3", "a4"]),
        ("A", 4.0, ["a2", "a5"]),
        ("B", 0.3, ["b1"]),
        ("B", 4.0, ["b2"]),
    ]
    schedule = lifelong_schedule(groups)
    assert [(e.episode_id, fresh) for e, fresh in schedule] == [
        ("a1", True), ("a3", False), ("a4", False), ("a2", True), ("a5", False),
        ("b1", True), ("b2", True),
    ]
    # Exactly 0.5 m apart is a different floor ("less than 0.5 m" is the same floor).
    assert len(make_lifelong_groups([ep("x", "C", 0.0), ep("y", "C", 0.5)])) == 2


def test_generated_episodes_are_reachable_and_consistent() -> None:
    world = generate_world(3)
    episodes = generate_objectnav_episodes(world, 25, seed=5)
    assert len(episodes) == 25 and len({e.episode_id for e in episodes}) == 25
    floors_used = set()
    for e in episodes:
        assert e.scene == world.name and e.world_seed == world.seed
        assert e.floor_z == world.floor_z(e.floor) == e.start_xyz[2]
        assert any(o.floor == e.floor for o in world.objects_of(e.goal_category))
        assert math.isfinite(e.shortest_path_length) and e.shortest_path_length >= 1.0
        start = e.start_xyz[:2]
        assert shortest_path_length(world, e.floor, start, e.goal_category) == pytest.approx(
            e.shortest_path_length
        )
        grid = floor_ground_truth(world, e.floor).grid
        assert grid.free[grid.world_to_cell(*start)]
        assert not is_success(world, e.goal_category, e.floor, *start)
        assert -math.pi <= e.start_yaw < math.pi
        floors_used.add(e.floor)
    assert floors_used == {f.index for f in world.floors}  # 2-floor world: both used


def test_min_shortest_path_is_respected() -> None:
    cfg = EpisodeConfig(min_shortest_path=3.0)
    episodes = generate_objectnav_episodes(small_world(), 10, seed=1, config=cfg)
    assert min(e.shortest_path_length for e in episodes) >= 3.0
    with pytest.raises(RuntimeError):
        generate_objectnav_episodes(
            small_world(), 3, seed=1, config=EpisodeConfig(100.0, tries_per_episode=5)
        )


def test_determinism_and_json_round_trip(tmp_path: Path) -> None:
    a = generate_dataset(seed=7, worlds=2, episodes_per_world=6)
    b = generate_dataset(seed=7, worlds=2, episodes_per_world=6)
    c = generate_dataset(seed=8, worlds=2, episodes_per_world=6)
    assert a == b and a != c
    assert sum(len(g.episodes) for g in a.groups) == 12
    assert a.seed == 7 and a.generator_version
    path = tmp_path / "dataset.json"
    save_dataset(a, path)
    loaded = load_dataset(path)
    assert loaded == a
    for ref in loaded.worlds:
        assert load_world(ref).content_hash() == ref.content_hash
    bad = dataclasses.replace(loaded.worlds[0], content_hash="0" * 64)
    with pytest.raises(ValueError):
        load_world(bad)
    with pytest.raises(ValueError):
        Dataset.from_dict({"format": "something else"})
    # Every group is one scene and one floor height.
    for g in loaded.groups:
        assert {e.scene for e in g.episodes} == {g.scene}
        assert all(abs(e.start_xyz[2] - g.floor_z) < 0.5 for e in g.episodes)
