"""SR, SPL with bootstrap confidence intervals, per-goal-index curves, failure causes.

SPL itself is :func:`sim_bridge.ground_truth.spl` (S · l / max(p, l)); this module only
aggregates per-episode values.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from oval_ros.benchmark.records import (
    FAILURE_CAUSES,
    NEVER_SAW,
    SAW_NOT_REACHED,
    TIMED_MODULES,
    TIMEOUT,
    WRONG_STOP,
    EpisodeRecord,
)


@dataclass(frozen=True)
class BootstrapConfig:
    """Percentile bootstrap of a mean: resample count, confidence level, seed."""

    resamples: int = 2000
    level: float = 0.95
    seed: int = 0


@dataclass(frozen=True)
class Estimate:
    """A mean with its bootstrap confidence interval (all as fractions, not %)."""

    mean: float
    low: float
    high: float


@dataclass(frozen=True)
class Summary:
    """SR and SPL of a set of episodes."""

    episodes: int
    sr: Estimate
    spl: Estimate


def bootstrap_ci(values: Sequence[float], config: BootstrapConfig | None = None) -> Estimate:
    """Mean of ``values`` and the percentile bootstrap interval at ``config.level``.

    Deterministic for a seed; an empty input gives NaNs, one value a zero-width interval.
    """
    cfg = config or BootstrapConfig()
    x = np.asarray(values, dtype=np.float64)
    if x.size == 0:
        return Estimate(float("nan"), float("nan"), float("nan"))
    rng = np.random.default_rng(cfg.seed)
    idx = rng.integers(0, x.size, size=(cfg.resamples, x.size))
    means = x[idx].mean(axis=1)
    tail = (1.0 - cfg.level) / 2.0
    low, high = np.quantile(means, [tail, 1.0 - tail])
    return Estimate(float(x.mean()), float(low), float(high))


@dataclass(frozen=True)
class PairedDifference:
    """Method a − method b on the same episodes: SR and SPL differences with paired
    bootstrap intervals (fractions), the discordant pairs (a only, b only) and the exact
    McNemar p of SR."""

    pairs: int
    sr: Estimate
    spl: Estimate
    a_only: int
    b_only: int
    mcnemar_p: float


def mcnemar_exact(a_only: int, b_only: int) -> float:
    """Two-sided exact McNemar p: the binomial test of the discordant pairs at 1/2."""
    n = a_only + b_only
    if n == 0:
        return 1.0
    k = min(a_only, b_only)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0 ** n
    return min(1.0, 2.0 * tail)


def paired_difference(a: Sequence[EpisodeRecord], b: Sequence[EpisodeRecord],
                      config: BootstrapConfig | None = None) -> PairedDifference:
    """a − b over the episodes both ran (matched by episode id): each bootstrap resample
    draws whole pairs, so the interval reflects the per-episode differences."""
    cfg = config or BootstrapConfig()
    rb = {r.episode_id: r for r in b}
    pairs = [(r, rb[r.episode_id]) for r in a if r.episode_id in rb]
    sr = [float(x.success) - float(y.success) for x, y in pairs]
    spl = [x.spl - y.spl for x, y in pairs]
    a_only = sum(1 for x, y in pairs if x.success and not y.success)
    b_only = sum(1 for x, y in pairs if y.success and not x.success)
    return PairedDifference(len(pairs), bootstrap_ci(sr, cfg), bootstrap_ci(spl, cfg),
                            a_only, b_only, mcnemar_exact(a_only, b_only))


def ordering_verdict(difference: Estimate) -> str:
    """'holds' when the paired interval lies above 0, 'reversed' below, else 'not resolved'."""
    if difference.low > 0.0:
        return "holds"
    if difference.high < 0.0:
        return "reversed"
    return "not resolved"


def summarise(records: Sequence[EpisodeRecord], config: BootstrapConfig | None = None
              ) -> Summary:
    """SR (mean of S) and SPL (mean of per-episode SPL) with their intervals."""
    return Summary(
        len(records),
        bootstrap_ci([1.0 if r.success else 0.0 for r in records], config),
        bootstrap_ci([r.spl for r in records], config),
    )


FIG5_LAST_INDEX = 10  # goals 1..10 get a point each; later ones share the bin "11+"


def by_goal_index(records: Iterable[EpisodeRecord], last: int = FIG5_LAST_INDEX
                  ) -> dict[int, tuple[float, float, int]]:
    """goal index in the group -> (SR, SPL, episodes): the paper's Fig. 5 curve; indices
    from ``last`` on (the 11th goal and later) are pooled under ``last``."""
    groups: dict[int, list[EpisodeRecord]] = {}
    for r in records:
        groups.setdefault(min(r.goal_index, last), []).append(r)
    return {
        k: (float(np.mean([r.success for r in rs])), float(np.mean([r.spl for r in rs])),
            len(rs))
        for k, rs in sorted(groups.items())
    }


def failure_cause(success: bool, stopped: bool, goal_seen: bool, reached_region: bool
                  ) -> str:
    """Why an episode failed ("" for a success), one cause per failure:

    - ``wrong_stop``: a STOP farther than the success distance from every goal instance;
    - ``never_saw_goal``: no STOP, and no frame showed an instance of the goal category;
    - ``saw_not_reached``: no STOP, the goal was in view, the robot never stood within
      the success distance;
    - ``timeout``: no STOP although the robot stood within the success distance at some
      step: the budget ran out before it stopped.
    """
    if success:
        return ""
    if stopped:
        return WRONG_STOP
    if not goal_seen:
        return NEVER_SAW
    return TIMEOUT if reached_region else SAW_NOT_REACHED


def failure_counts(records: Iterable[EpisodeRecord]) -> dict[str, int]:
    """Count of each failure cause (every cause present, zeros included)."""
    counts = Counter(r.failure for r in records if r.failure)
    return {cause: counts.get(cause, 0) for cause in FAILURE_CAUSES}


def time_per_step(records: Iterable[EpisodeRecord]) -> dict[str, float]:
    """Mean seconds per step of each timed module over all steps of ``records``."""
    steps = 0
    total: dict[str, float] = dict.fromkeys(TIMED_MODULES, 0.0)
    for r in records:
        steps += r.steps
        for name in TIMED_MODULES:
            total[name] += r.timing.get(name, 0.0)
    return {name: (total[name] / steps if steps else float("nan")) for name in TIMED_MODULES}


MEMORY_FIGURES: tuple[str, ...] = ("mem_entries", "mem_entries_per_seen_object",
                                   "mem_entries_per_matched_object", "mem_label_purity",
                                   "mem_recall")


def memory_summary(records: Sequence[EpisodeRecord]) -> dict[str, float]:
    """Means over the episodes' end-of-episode snapshots of each ``MEMORY_FIGURES`` value
    (undefined ones skipped), and ``wrong_candidate_share``: wrong over all returned
    candidates (NaN where nothing to average)."""
    out: dict[str, float] = {}
    for name in MEMORY_FIGURES:
        values = [float(v) for v in (getattr(r, name) for r in records) if v is not None]
        out[name] = float(np.mean(values)) if values else float("nan")
    returned = sum(r.candidates_returned for r in records)
    wrong = sum(r.wrong_candidates for r in records)
    out["wrong_candidate_share"] = wrong / returned if returned else float("nan")
    return out
