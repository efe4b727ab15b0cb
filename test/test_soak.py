"""The soak's measurements (no ROS): RSS from /proc, growth after the warm-up, per reset."""

from __future__ import annotations

import os

import pytest

from oval_testing.soak import Sample, SoakResult, growth, reset_growth, rss_kib


def test_rss_is_read_from_proc_and_a_gone_process_gives_none() -> None:
    own = rss_kib(os.getpid())
    assert own is not None and own > 1000  # a Python process holds more than 1 MiB
    assert rss_kib(2**22 + 12345) is None  # beyond pid_max: no such process


def test_growth_counts_from_the_first_sample_after_the_warm_up() -> None:
    result = SoakResult(samples=[
        Sample(0.0, {"memory": 100, "mapping": 50}, 0, 0),  # start-up: not counted
        Sample(600.0, {"memory": 200, "mapping": 100}, 10, 5),
        Sample(3600.0, {"memory": 230, "mapping": 100, "late": 7}, 20, 60),
    ])
    assert growth(result, 600.0) == {"memory": (200, 230, pytest.approx(1.15)),
                                     "mapping": (100, 100, 1.0)}
    assert growth(result, 3000.0) == {}  # one sample after the warm-up: nothing to compare


def test_growth_per_reset_compares_the_last_cycle_with_the_first_after_the_warm_up() -> None:
    # The cache of worlds fills in the first cycles (before 600 s): not a leak.
    filling = SoakResult(resets=[(0.0, 4, 190), (60.0, 5, 200), (700.0, 4, 240),
                                 (800.0, 5, 250), (900.0, 4, 240), (1000.0, 5, 250)])
    assert reset_growth(filling, 2, 600.0) == pytest.approx(1.0)
    leaking = SoakResult(resets=[(t, 4, 200 + t / 10) for t in (600.0, 700.0, 800.0, 900.0)])
    assert reset_growth(leaking, 2, 600.0) == pytest.approx(285 / 265)
    assert reset_growth(leaking, 2, 700.0) is None  # one cycle after the warm-up
