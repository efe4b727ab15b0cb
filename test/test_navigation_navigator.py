"""The navigation node's ROS-free state: inputs into the frames and the mirror, goals
started through the acceptance rule (no ROS)."""

from __future__ import annotations

import numpy as np

from oval_ros.goals.labels import LabelConfig, LabelPreprocessor
from oval_ros.mapping.frontiers import Frontier
from oval_ros.mapping.obstacle_map import ObstacleMapConfig, OccupancyExport
from oval_ros.memory.entry import EvidenceConfig
from oval_ros.memory.feed import MemoryUpdate
from oval_ros.memory.query import QueryConfig
from oval_ros.navigation.acceptance import RunningGoal
from oval_ros.navigation.agent import AgentConfig, episode_seed
from oval_ros.navigation.goal_runner import GoalRunner, QueryAnswer, RunnerConfig, SendQuery
from oval_ros.navigation.navigator import CallbackReporter, Navigator, NavigatorSetup
from oval_ros.robot import DEFAULT_ROBOT

S = 1_000_000_000
SETUP = NavigatorSetup(DEFAULT_ROBOT, ObstacleMapConfig(resolution=0.05), QueryConfig(),
                       EvidenceConfig(), seed=3, action_service="sim/step",
                       max_future_ns=2 * S, slop_ns=0)


def navigator() -> tuple[Navigator, list[tuple[str, str]], list[tuple[int, list[str]]]]:
    log: list[tuple[str, str]] = []
    rejections: list[tuple[int, list[str]]] = []
    reporter = CallbackReporter(lambda t: log.append(("info", t)),
                                lambda t: log.append(("warn", t)),
                                lambda r, d: log.append((r, d)))
    nav = Navigator(SETUP, reporter, lambda i, terms: rejections.append((i, list(terms))),
                    LabelPreprocessor(LabelConfig()), RunnerConfig(), AgentConfig())
    return nav, log, rejections


def test_a_float32_resolution_is_snapped_and_a_stale_map_refused() -> None:
    nav, log, _ = navigator()
    occ = OccupancyExport(np.zeros((4, 6), np.int8), (1.0, 2.0), float(np.float32(0.05)))
    assert occ.resolution != 0.05
    nav.take_map(5 * S, occ, 10 * S)
    assert nav.view.obstacle_map().config.resolution == 0.05
    newer = OccupancyExport(np.zeros((8, 8), np.int8), (0.0, 0.0), 0.05)
    nav.take_map(4 * S, newer, 10 * S)  # older than the map applied: refused
    assert [r for r, _ in log] == ["stale_frame"]
    nav.take_frontiers(5 * S, [Frontier(1, (1.0, 1.0), 5, np.zeros((0, 2), np.int64))], 10 * S)
    assert [f.id for f in nav.view.frontiers((0.0, 0.0))] == [1]


def test_memory_updates_are_applied_in_order_and_implausible_ones_refused() -> None:
    nav, log, _ = navigator()
    ahead = MemoryUpdate(session=1, revision=1, full=True, stamp=20 * S, entries=())
    assert not nav.take_memory(ahead, 10 * S)  # beyond max_future of the clock
    assert len(log) == 1, log
    assert nav.feed.revision != 1
    snapshot = MemoryUpdate(session=1, revision=1, full=True, stamp=5 * S, entries=())
    assert nav.take_memory(snapshot, 10 * S)
    assert nav.feed.revision == 1
    assert not nav.take_memory(snapshot, 10 * S)  # already in the copy
    gap = MemoryUpdate(session=1, revision=3, full=False, stamp=6 * S, entries=())
    assert not nav.take_memory(gap, 10 * S)  # waits for revision 2


def test_a_goal_is_started_or_refused_through_the_rule() -> None:
    nav, _, _ = navigator()
    runner = nav.accept("  the cup ", ["mug"], "kitchen", None, 0.0)
    assert isinstance(runner, GoalRunner)
    assert (runner.text, runner.synonyms, nav.lifelong.group) == ("the cup", ("mug",),
                                                                   "kitchen")
    assert runner.tick(0.0) == SendQuery("the cup", ("mug",))
    busy = nav.accept("toilet", [], "", RunningGoal(runner.text, runner.goal_id), 0.0)
    assert isinstance(busy, str) and busy.startswith("busy with goal 'the cup'")
    assert nav.accept("wall", [], "", None, 0.0).startswith("refused goal: label_junk")
    again = nav.accept("sofa", [], "", None, 0.0)  # an empty group keeps the current one
    assert isinstance(again, GoalRunner) and nav.lifelong.group == "kitchen"


def test_each_goal_gets_the_next_seeded_episode() -> None:
    nav, _, _ = navigator()
    answer = QueryAnswer(True, "", ("cup", "mug"), ("parsed", "lexicon"), ("green",), True)
    runs = [nav._new_run(answer) for _ in range(2)]
    assert nav.goals_started == 2
    assert (runs[0].goal, runs[0].synonyms, runs[0].preferences) == ("cup", ["mug"],
                                                                     ("green",))
    # A known goal STOPs on arrival by default; an ambiguous or unknown one is verified.
    assert not runs[0].verify
    ambiguous = QueryAnswer(True, "", ("cup", "glass"), ("parsed", "embedding"), (), True,
                            ("cup", "window"))
    unknown = QueryAnswer(True, "", ("zorbl",), ("parsed",), (), False)
    assert nav._new_run(ambiguous).verify and nav._new_run(unknown).verify
    drawn = [int(r.agent.rng.integers(1 << 30)) for r in runs]
    assert drawn == [int(np.random.default_rng(episode_seed(3, k)).integers(1 << 30))
                     for k in (0, 1)]
