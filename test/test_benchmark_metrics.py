"""Benchmark metrics against hand-computed cases."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from oval_ros.benchmark.metrics import (
    BootstrapConfig,
    Estimate,
    bootstrap_ci,
    by_goal_index,
    failure_cause,
    failure_counts,
    mcnemar_exact,
    memory_summary,
    ordering_verdict,
    paired_difference,
    summarise,
    time_per_step,
)
from oval_ros.benchmark.records import EpisodeRecord
from sim_bridge.ground_truth import spl


def record(goal_index: int = 0, success: bool = True, spl_value: float = 1.0,
           failure: str = "", steps: int = 10, timing: dict[str, float] | None = None
           ) -> EpisodeRecord:
    return EpisodeRecord(
        method="oval", setting="lifelong", episode_id=f"e{goal_index}_{spl_value}",
        scene="s", group_index=0, goal_index=goal_index, goal="cup", starts_fresh=goal_index == 0,
        floor=0, start_x=0.0, start_y=0.0, start_yaw=0.0, end_x=1.0, end_y=1.0,
        success=success, stopped=success, spl=spl_value, shortest=2.0, path_length=3.0,
        steps=steps, end_reason="verified", failure=failure, goal_seen=True,
        first_seen_step=0, reached_goal_region=success, memory_used=False,
        candidates_tried=0, frontiers_tried=0, timing=timing or {},
    )


def test_spl_hand_cases() -> None:
    assert spl(True, 4.0, 8.0) == pytest.approx(0.5)  # a detour of twice l
    assert spl(True, 4.0, 4.0) == pytest.approx(1.0)
    assert spl(True, 4.0, 3.5) == pytest.approx(1.0)  # p < l (discretisation): capped at 1
    assert spl(False, 4.0, 4.0) == 0.0
    assert spl(True, 0.0, 0.0) == 1.0  # zero-length goal, no motion
    assert spl(True, 0.0, 2.0) == 0.0  # zero-length goal, wandered off and back
    with pytest.raises(ValueError):
        spl(True, math.inf, 1.0)


def test_bootstrap_contains_mean_and_is_deterministic() -> None:
    values = [1.0, 0.0, 1.0, 1.0, 0.0, 1.0, 0.0, 1.0, 1.0, 1.0]
    a = bootstrap_ci(values, BootstrapConfig(seed=3))
    b = bootstrap_ci(values, BootstrapConfig(seed=3))
    c = bootstrap_ci(values, BootstrapConfig(seed=4))
    assert a == b
    assert (a.low, a.high) != (c.low, c.high)
    assert a.mean == pytest.approx(0.7)
    assert a.low < a.mean < a.high
    assert 0.3 <= a.low <= 0.6 and 0.8 <= a.high <= 1.0  # binomial n=10: roughly +-0.28
    ones = bootstrap_ci([1.0] * 5)
    assert (ones.mean, ones.low, ones.high) == (1.0, 1.0, 1.0)
    assert math.isnan(bootstrap_ci([]).mean)


def test_bootstrap_narrows_with_more_data() -> None:
    rng = np.random.default_rng(0)
    small = bootstrap_ci(list(rng.random(20)))
    large = bootstrap_ci(list(rng.random(2000)))
    assert large.high - large.low < (small.high - small.low) / 4


def test_summary_sr_and_spl() -> None:
    records = [record(0, True, 0.5), record(1, False, 0.0, "wrong_stop"),
               record(2, True, 1.0), record(3, False, 0.0, "timeout")]
    s = summarise(records)
    assert s.episodes == 4
    assert s.sr.mean == pytest.approx(0.5)
    assert s.spl.mean == pytest.approx(0.375)


def test_by_goal_index_curve() -> None:
    records = [record(0, True, 0.2), record(0, False, 0.0, "timeout"), record(1, True, 0.8),
               record(1, True, 0.6)]
    curve = by_goal_index(records)
    assert curve[0] == pytest.approx((0.5, 0.1, 2))
    assert curve[1] == pytest.approx((1.0, 0.7, 2))


def test_failure_cause_partition() -> None:
    assert failure_cause(True, True, True, True) == ""
    assert failure_cause(False, True, True, True) == "wrong_stop"
    assert failure_cause(False, True, False, False) == "wrong_stop"
    assert failure_cause(False, False, False, False) == "never_saw_goal"
    assert failure_cause(False, False, True, False) == "saw_not_reached"
    assert failure_cause(False, False, True, True) == "timeout"
    counts = failure_counts([record(0, False, 0.0, "timeout"), record(1, False, 0.0, "timeout"),
                             record(2)])
    assert counts == {"never_saw_goal": 0, "saw_not_reached": 0, "wrong_stop": 0, "timeout": 2}


def test_time_per_step_weights_by_steps() -> None:
    t = time_per_step([record(0, steps=10, timing={"render": 1.0, "agent": 0.5}),
                       record(1, steps=30, timing={"render": 1.0, "agent": 0.1})])
    assert t["render"] == pytest.approx(2.0 / 40)
    assert t["agent"] == pytest.approx(0.6 / 40)
    assert t["memory"] == 0.0


def test_mcnemar_exact_hand_cases() -> None:
    assert mcnemar_exact(0, 0) == 1.0
    assert mcnemar_exact(5, 5) == 1.0
    # 8 discordant pairs all one way: 2 * 0.5^8.
    assert mcnemar_exact(8, 0) == pytest.approx(2 / 256)
    assert mcnemar_exact(0, 8) == mcnemar_exact(8, 0)
    # 1 vs 9: 2 * (C(10,0) + C(10,1)) / 2^10.
    assert mcnemar_exact(1, 9) == pytest.approx(2 * 11 / 1024)


def test_paired_difference_pairs_by_episode_and_resamples_pairs() -> None:
    a = [record(i, success=i % 4 != 0, spl_value=0.5 if i % 4 else 0.0) for i in range(40)]
    b = [dataclasses.replace(r, method="b", success=False, spl=0.0) for r in a]
    b[1] = dataclasses.replace(b[1], success=True, spl=0.5)  # one pair both succeed
    d = paired_difference(a, b[::-1])  # order does not matter: pairs by episode id
    assert d.pairs == 40 and (d.a_only, d.b_only) == (29, 0)
    assert d.sr.mean == pytest.approx(29 / 40)
    assert d.spl.mean == pytest.approx(29 * 0.5 / 40)
    assert d.sr.low > 0.5 and d.mcnemar_p < 1e-6
    assert ordering_verdict(d.sr) == "holds"
    assert ordering_verdict(Estimate(-0.2, -0.3, -0.1)) == "reversed"
    assert ordering_verdict(Estimate(0.1, -0.05, 0.2)) == "not resolved"
    # Unpaired episodes are left out.
    assert paired_difference(a[:10], b[5:]).pairs == 5


def test_memory_summary_averages_defined_values() -> None:
    rs = [dataclasses.replace(record(0), mem_entries=10, mem_entries_per_seen_object=1.0,
                              mem_label_purity=0.8, candidates_returned=4,
                              wrong_candidates=1),
          dataclasses.replace(record(1), mem_entries=20, mem_entries_per_seen_object=2.0,
                              mem_label_purity=None, candidates_returned=0)]
    q = memory_summary(rs)
    assert q["mem_entries"] == 15.0 and q["mem_entries_per_seen_object"] == 1.5
    assert q["mem_label_purity"] == 0.8 and math.isnan(q["mem_recall"])
    assert q["wrong_candidate_share"] == 0.25


def test_goal_index_curve_pools_goals_after_the_tenth() -> None:
    records = [record(k, success=k % 2 == 0, spl_value=0.5 if k % 2 == 0 else 0.0)
               for k in range(13)]
    curve = by_goal_index(records)
    assert sorted(curve) == list(range(11))
    assert curve[9] == (0.0, 0.0, 1)  # the 10th goal on its own
    assert curve[10] == (pytest.approx(2 / 3), pytest.approx(1 / 3), 3)  # goals 11-13
