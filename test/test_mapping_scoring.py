"""OVAL frontier score terms against hand-computed values, choice, co-occurrence."""

from __future__ import annotations

import math

import numpy as np
import pytest

from oval_ros.mapping.frontiers import Frontier
from oval_ros.mapping.scoring import (
    Choice,
    CooccurrenceTable,
    ScoringConfig,
    choose_frontier,
    choose_index,
    distance_term,
    footprint_term,
    gaussian_kernel,
    nearest_frontier,
    score_frontiers,
    semantic_term,
)

CFG = ScoringConfig()


@pytest.fixture(scope="module")
def table() -> CooccurrenceTable:
    return CooccurrenceTable.load()


def test_gaussian_kernel_values() -> None:
    g = gaussian_kernel([[1.0, 0.0], [0.0, 2.0]], [[0.0, 0.0]], 1.0)
    np.testing.assert_allclose(g[:, 0], [math.exp(-0.5), math.exp(-2.0)])
    gn = gaussian_kernel([[0.0, 0.0]], [[0.0, 0.0]], 2.0, normalised=True)
    assert gn[0, 0] == pytest.approx(1.0 / (2.0 * math.pi * 4.0))


def test_distance_term_with_threshold() -> None:
    pf = [[1.0, 1.0], [3.0, 4.0], [6.0, 0.0]]
    o = distance_term(pf, [0.0, 0.0], ScoringConfig(d_th=5.0))
    np.testing.assert_allclose(o, [math.exp(-1.0), math.exp(-12.5), 0.0])
    o2 = distance_term(pf, [0.0, 0.0], ScoringConfig(d_th=2.0, a_d=2.0, sigma_d=2.0))
    np.testing.assert_allclose(o2, [2.0 * math.exp(-2.0 / 8.0), 0.0, 0.0])


def test_semantic_term_hand_computed() -> None:
    # Two objects: at distance 1 with P = 1, at distance 2 with P = 1/3.
    o = semantic_term([[0.0, 0.0]], [[1.0, 0.0], [0.0, 2.0]], [1.0, 1.0 / 3.0], CFG)
    assert o[0] == pytest.approx(0.5 * (math.exp(-0.5) + math.exp(-2.0) / 3.0))
    assert semantic_term([[0.0, 0.0]], np.zeros((0, 2)), [], CFG)[0] == 0.0


def test_footprint_term_hand_computed() -> None:
    o = footprint_term([[0.0, 0.0], [10.0, 0.0]], [[0.0, 0.0], [1.0, 0.0], [1.0, 0.0]], CFG)
    assert o[0] == pytest.approx(-(1.0 + 2.0 * math.exp(-0.5)))
    assert o[1] == pytest.approx(-(math.exp(-50.0) + 2.0 * math.exp(-40.5)))


def test_cooccurrence_probability(table: CooccurrenceTable) -> None:
    assert table.groups_of("toilet") == {"bathroom"}
    assert table.probability("toilet", "sink") == 1.0
    assert table.probability("toilet", "white bathroom sink") == 1.0
    assert table.probability("toilet", "cup") == 0.0
    assert table.probability("cup", "sink") == pytest.approx(1.0 / 3.0)  # kitchen/office/dining
    assert table.probability("remote control", "grey couch") == 1.0  # alias couch -> sofa
    assert table.groups_of("cupboard") == {"kitchen"}  # alias, and 'cup' is not a word of it
    assert table.groups_of("two books") == table.groups_of("book")  # plural
    assert table.probability("spaceship", "sink") == 0.0  # goal outside the table


def test_score_sums_enabled_terms(table: CooccurrenceTable) -> None:
    pf = [[1.0, 0.0], [0.0, 2.0]]
    robot, traj = [0.0, 0.0], [[0.0, 0.0]]
    objects = [((0.0, 2.0), "bathroom sink")]
    full = score_frontiers(pf, robot, traj, objects, "toilet", table)
    o_d = distance_term(pf, robot, CFG)
    o_s = semantic_term(pf, [[0.0, 2.0]], [1.0], CFG)
    o_f = footprint_term(pf, traj, CFG)
    np.testing.assert_allclose(full, o_d + o_s + o_f)
    no_sem = score_frontiers(pf, robot, traj, objects, "toilet", table,
                             ScoringConfig(use_semantic=False))
    np.testing.assert_allclose(no_sem, o_d + o_f)
    only_f = score_frontiers(pf, robot, traj, objects, "toilet", table,
                             ScoringConfig(use_distance=False, use_semantic=False))
    np.testing.assert_allclose(only_f, o_f)
    # Unknown goal: the semantic term vanishes.
    np.testing.assert_allclose(
        score_frontiers(pf, robot, traj, objects, "spaceship", table), o_d + o_f
    )


def _frontiers(points: list[tuple[float, float]]) -> list[Frontier]:
    return [Frontier(i, p, 10, np.zeros((10, 2), dtype=np.int64)) for i, p in enumerate(points)]


def test_semantic_hint_changes_the_choice(table: CooccurrenceTable) -> None:
    fr = _frontiers([(2.0, 0.0), (-2.0, 0.0)])  # symmetric about the robot
    objects = [((-2.5, 0.0), "sink")]
    chosen = choose_frontier(fr, (0.0, 0.0), [(0.0, 0.0)], objects, "toilet", table)
    assert chosen.id == 1
    chosen = choose_frontier(fr, (0.0, 0.0), [(0.0, 0.0)], objects, "sofa", table)
    assert chosen.id == 0  # tie without semantics → lowest index


def test_softmax_choice_is_seeded() -> None:
    scores = np.array([0.1, 0.5, 0.3, -0.2])
    cfg = ScoringConfig(choice=Choice.SOFTMAX, temperature=0.2)
    draws = [choose_index(scores, cfg, np.random.default_rng(7)) for _ in range(5)]
    assert len(set(draws)) == 1
    rng_a, rng_b = np.random.default_rng(3), np.random.default_rng(3)
    a = [choose_index(scores, cfg, rng_a) for _ in range(200)]
    b = [choose_index(scores, cfg, rng_b) for _ in range(200)]
    assert a == b
    counts = np.bincount(a, minlength=4) / 200.0
    p = np.exp(scores / 0.2) / np.exp(scores / 0.2).sum()
    np.testing.assert_allclose(counts, p, atol=0.08)
    with pytest.raises(ValueError):
        choose_index(scores, cfg, None)


def test_nearest_frontier_baseline() -> None:
    fr = _frontiers([(3.0, 0.0), (1.0, 1.0), (0.0, -2.0)])
    assert nearest_frontier(fr, (0.0, 0.0)).id == 1
    assert nearest_frontier(fr, (0.0, 0.0), [4.0, np.inf, 2.5]).id == 2
