"""Lifelong grouping and carry-over, and serial == parallel for the benchmark runner."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
from PIL import Image

from oval_ros.benchmark.dataset import build_dataset, trim_dataset
from oval_ros.benchmark.episode import (
    LIFELONG,
    STANDARD,
    GroupTask,
    RunSettings,
    stream_seed,
    worker_wordnet,
)
from oval_ros.benchmark.pictures import PictureRequest, picture_name
from oval_ros.benchmark.records import EpisodeRecord
from oval_ros.benchmark.runner import execute, make_tasks, run_benchmark
from oval_ros.goals import synonyms
from sim_bridge.episodes import (
    Dataset,
    Episode,
    lifelong_schedule,
    load_world,
    make_lifelong_groups,
)
from sim_bridge.ground_truth import shortest_path_length

TINY = RunSettings(seed=5, width=160, height=120, max_steps=30)


def crafted(eid: str, scene: str, z: float) -> Episode:
    return Episode(eid, scene, 1, 0, z, (1.0, 1.0, z), 0.0, "cup", 2.0)


def test_grouping_rule_on_crafted_list() -> None:
    eps = [crafted("a0", "A", 0.0), crafted("b0", "B", 0.0), crafted("a1", "A", 0.3),
           crafted("a2", "A", 4.0), crafted("a3", "A", 0.1), crafted("a4", "A", 3.8)]
    groups = make_lifelong_groups(eps)
    assert [[e.episode_id for e in g.episodes] for g in groups] == [
        ["a0", "a1", "a3"], ["a2", "a4"], ["b0"]]
    schedule = [(e.episode_id, fresh) for e, fresh in lifelong_schedule(groups)]
    assert schedule == [("a0", True), ("a1", False), ("a3", False), ("a2", True),
                        ("a4", False), ("b0", True)]


def test_stream_seeds_depend_on_keys_only() -> None:
    assert stream_seed(1, 2) == stream_seed(1, 2)
    assert len({stream_seed(1, 2), stream_seed(1, 3), stream_seed(2, 2),
                stream_seed(1, 2, 0)}) == 4
    assert 0 <= stream_seed(7, 0, 0) < 2**63


@pytest.fixture(scope="module")
def tiny_dataset() -> Dataset:
    return build_dataset(seed=3, worlds=2, episodes_per_group=2)


def test_dataset_groups_are_trimmed(tiny_dataset: Dataset) -> None:
    assert len(tiny_dataset.groups) >= 2
    assert all(1 <= len(g.episodes) <= 2 for g in tiny_dataset.groups)
    one = trim_dataset(tiny_dataset, 1)
    assert all(len(g.episodes) == 1 for g in one.groups)


def test_lifelong_carry_over_and_standard_starts(tiny_dataset: Dataset) -> None:
    group = next(g for g in tiny_dataset.groups if len(g.episodes) == 2)
    ref = next(w for w in tiny_dataset.worlds if w.name == group.scene)
    task = GroupTask("oval", LIFELONG, 0, group, ref, TINY)
    life: list[EpisodeRecord] = execute([task], workers=1)
    first, second = life
    ep0, ep1 = group.episodes
    assert (first.starts_fresh, second.starts_fresh) == (True, False)
    assert (first.start_x, first.start_y) == (ep0.start_xyz[0], ep0.start_xyz[1])
    # The second goal starts where the first ended, and l is recomputed from there.
    assert (second.start_x, second.start_y) == (first.end_x, first.end_y)
    world = load_world(ref)
    expected = shortest_path_length(world, ep1.floor, (first.end_x, first.end_y),
                                    ep1.goal_category)
    assert second.shortest == pytest.approx(expected)
    assert second.goal_index == 1
    task = GroupTask("oval", STANDARD, 0, group, ref, TINY)
    std: list[EpisodeRecord] = execute([task], workers=1)
    assert all(r.starts_fresh for r in std)
    assert (std[1].start_x, std[1].start_y) == (ep1.start_xyz[0], ep1.start_xyz[1])
    assert std[1].shortest == pytest.approx(ep1.shortest_path_length)
    assert math.isfinite(std[1].shortest)


def fake_episode(task: GroupTask) -> list[tuple[str, int, int]]:
    """A trivial task function: a value from (seed, group, episode) only."""
    return [(e.episode_id, i, stream_seed(task.settings.seed, task.group_index, i) % 1000)
            for i, e in enumerate(task.group.episodes)]


def test_execute_order_is_worker_independent(tiny_dataset: Dataset) -> None:
    tasks = make_tasks(tiny_dataset, ["oval", "vlfm-like"], [LIFELONG], TINY)
    serial = execute(tasks, workers=1, function=fake_episode)
    parallel = execute(tasks, workers=2, function=fake_episode)
    assert serial == parallel
    assert len(serial) == 2 * sum(len(g.episodes) for g in tiny_dataset.groups)


def test_serial_and_parallel_runs_are_identical(tiny_dataset: Dataset) -> None:
    ds = trim_dataset(tiny_dataset, 2)
    groups = ds.groups[:2]
    ds = type(ds)(ds.seed, ds.generator_version, ds.worlds, groups)
    tasks = make_tasks(ds, ["oval"], [LIFELONG], TINY)
    serial = run_benchmark(tasks, workers=1)
    parallel = run_benchmark(tasks, workers=2)
    assert [r.outcome() for r in serial] == [r.outcome() for r in parallel]
    assert [r.episode_id for r in serial] == sorted(r.episode_id for r in serial)
    assert all(r.timing["render"] > 0.0 for r in parallel)
    for r in serial:  # φ and C are recorded exactly for verified STOPs
        assert (r.stop_phi is not None) == (r.end_reason == "verified")
        assert (r.stop_confidence is not None) == (r.end_reason == "verified")


def test_failure_pictures_change_nothing_and_cover_failures(tiny_dataset: Dataset,
                                                           tmp_path: Path) -> None:
    group = tiny_dataset.groups[0]
    ref = next(w for w in tiny_dataset.worlds if w.name == group.scene)
    plain = execute([GroupTask("oval", LIFELONG, 0, group, ref, TINY)], workers=1)
    request = PictureRequest(str(tmp_path), ("oval",))
    drawn = execute([GroupTask("oval", LIFELONG, 0, group, ref, TINY, request)], workers=1)
    assert [r.outcome() for r in drawn] == [r.outcome() for r in plain]
    failed = {picture_name(r) for r in drawn if not r.success}
    assert failed, "30 steps should leave a failure to draw"
    assert {p.name for p in tmp_path.glob("*.png")} == failed
    img = Image.open(tmp_path / sorted(failed)[0])
    world = load_world(ref)
    assert img.width > 100 and img.height > 100 and world.name in sorted(failed)[0]
    assert not PictureRequest(str(tmp_path), ("vlfm-like",)).wants(drawn[0])


def test_unknown_method_or_setting_is_refused(tiny_dataset: Dataset) -> None:
    with pytest.raises(ValueError, match="unknown method"):
        make_tasks(tiny_dataset, ["ovall"], [LIFELONG], TINY)
    with pytest.raises(ValueError, match="unknown setting"):
        make_tasks(tiny_dataset, ["oval"], ["forever"], TINY)


def test_typed_wordings_are_told_to_the_robot_and_judged_by_category(
        tiny_dataset: Dataset, tmp_path: Path) -> None:
    """A wording that resolves like its category gives the same episode, judged by the
    category (not by the typed text), with the wording recorded."""
    group = next(g for g in tiny_dataset.groups if len(g.episodes) == 2)
    ref = next(w for w in tiny_dataset.worlds if w.name == group.scene)
    cats = sorted({e.goal_category for e in group.episodes})
    items = "\n".join(f"  {c}:\n    - {{text: 'please find the {c}', kind: article}}"
                      for c in cats)
    wordings = tmp_path / "wordings.yaml"
    wordings.write_text(f"version: 1\nwordings:\n{items}\nnegatives: []\n", encoding="utf-8")
    typed = dataclasses.replace(TINY, goal_wordings=str(wordings))
    names = execute([GroupTask("oval", STANDARD, 0, group, ref, TINY)], workers=1)
    told = execute([GroupTask("oval", STANDARD, 0, group, ref, typed)], workers=1)
    assert [r.goal_text for r in told] == [f"please find the {e.goal_category}"
                                           for e in group.episodes]
    assert all(r.goal_text == "" for r in names)
    for a, b in zip(names, told, strict=True):
        assert {**a.outcome(), "goal_text": ""} == {**b.outcome(), "goal_text": ""}


def test_a_run_with_wordnet_refuses_a_worker_without_its_data(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # A worker whose install lost the packaged data file.
    monkeypatch.setattr(synonyms, "DEFAULT_WORDNET", tmp_path / "absent.json.gz")
    with pytest.raises(RuntimeError, match="cannot read its data"):
        worker_wordnet()


def test_wordnet_answers_only_goals_the_lexicon_lacks_in_the_harness() -> None:
    from oval_ros.benchmark.episode import BenchSystem
    from oval_ros.benchmark.methods import method_config
    from oval_ros.goals.resolution import GoalResolver
    from sim_bridge.world_generator import generate_world

    config = method_config("oval", RunSettings().base_config())
    with BenchSystem(generate_world(4), config, 0, wordnet=True) as system:
        resolver = GoalResolver(system.synonyms)
        assert (resolver.resolve("telly").goal, resolver.resolve("telly").via) == ("tv",
                                                                                  "wordnet")
        # WordNet identifies the concept; the search is the concept's (no "pot").
        assert resolver.resolve("john").terms == resolver.resolve("toilet").terms
        tv = system.synonyms.expand("tv")
        assert tv.layers == ("lexicon",) and tv.skipped["wordnet"] == "lexicon answered"
    with BenchSystem(generate_world(4), config, 0) as system:  # the default: no WordNet
        assert GoalResolver(system.synonyms).resolve("telly").via == ""
