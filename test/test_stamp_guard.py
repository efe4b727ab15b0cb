"""The stamp guard: future stamps refused, time going back taken as a source restart."""

from __future__ import annotations

from typing import Any

import pytest

from oval_ros.stamp_guard import NS, StampGuard, StampGuardConfig
from oval_ros.sync import StampSynchronizer

STREAMS = ("depth", "pose")


class Recorder:
    """A guard over a fresh synchroniser, with everything it reports kept."""

    def __init__(self, max_future: float = 2.0, max_backwards: float = 1.0) -> None:
        self.refused: list[str] = []
        self.restarts: list[str] = []
        self.discarded: list[str] = []
        self.sync = StampSynchronizer(STREAMS, on_discard=self.discarded.append)
        self.guard = StampGuard(self.sync, StampGuardConfig(max_future, max_backwards),
                                on_refuse=self.refused.append, on_restart=self.restarts.append)

    def frame(self, t: float, clock: float) -> dict[str, Any] | None:
        """Both streams at ``t`` seconds while the node's clock reads ``clock`` seconds."""
        stamp, now = round(t * NS), round(clock * NS)
        assert self.guard.add("depth", stamp, f"d{t}", now) == []
        sets = self.guard.add("pose", stamp, f"p{t}", now)
        assert len(sets) <= 1
        return sets[0] if sets else None


def test_a_far_future_set_is_refused_and_the_next_genuine_one_delivered() -> None:
    r = Recorder()
    assert r.frame(10.0, 10.0) == {"depth": "d10.0", "pose": "p10.0"}
    assert r.frame(10.0 + 1e6, 10.1) is None
    assert r.guard.refused == 2 and len(r.refused) == 2  # both items of the set
    assert "more than 2 s ahead of the node's clock (10.100 s)" in r.refused[0]
    assert r.sync.newest_complete == 10 * NS  # never reached the synchroniser
    assert r.frame(10.25, 10.25) == {"depth": "d10.25", "pose": "p10.25"}
    assert not r.restarts and not r.discarded


def test_without_the_guard_one_future_set_poisons_the_synchroniser() -> None:
    # What the guard is for: the bare synchroniser then drops every genuine frame.
    sync = StampSynchronizer(STREAMS)
    for t in (10.0, 10.0 + 1e6, 10.25, 11.0):
        sync.add("depth", round(t * NS), t)
        done = sync.add("pose", round(t * NS), t)
        assert bool(done) == (t in (10.0, 10.0 + 1e6)), t


def test_stamps_a_little_ahead_of_the_clock_are_accepted() -> None:
    # A frame handled before the /clock message of its own tick is one step ahead.
    r = Recorder(max_future=2.0)
    assert r.frame(1.25, 1.0) is not None
    assert r.frame(3.0, 1.0) is not None  # exactly max_future ahead: still genuine
    assert r.frame(3.0 + 1e-6, 1.0) is None and r.guard.refused == 2


def test_unknown_clock_skips_the_future_rule_until_the_clock_is_known() -> None:
    # use_sim_time before the first /clock: the node's clock reads 0.
    r = Recorder()
    assert r.frame(1e6, 0.0) is not None  # cannot be judged yet
    assert not r.refused and not r.restarts
    # /clock arrives: the newest set is now far ahead of it, so the clock is believed.
    assert r.frame(2.0, 2.0) is not None
    assert r.guard.restarts == 1 and r.guard.refused == 0
    assert r.restarts[0].startswith("time went back from 1000000.000 s to 2.000 s")
    assert "resetting the frame synchroniser" in r.restarts[0]


def test_the_node_clock_going_back_resets_even_for_a_small_step_back() -> None:
    # sim_bridge restarted after 1.5 s of sim time; its new frames are only 1.25 s older,
    # within max_backwards, but /clock went back below the newest set.
    r = Recorder(max_future=0.5, max_backwards=2.0)
    assert r.frame(1.5, 1.5) is not None
    assert r.frame(0.25, 0.25) == {"depth": "d0.25", "pose": "p0.25"}
    assert r.guard.restarts == 1 and "(the node's clock)" in r.restarts[0]


def test_stamps_starting_again_near_zero_are_a_restart_not_a_drop() -> None:
    # Without use_sim_time (wall clock far ahead): the source's time begins again.
    wall = 1.7e9
    r = Recorder()
    for t in (500.0, 500.25):
        assert r.frame(t, wall) is not None
    assert r.frame(0.25, wall) == {"depth": "d0.25", "pose": "p0.25"}
    assert r.guard.restarts == 1 and not r.refused
    assert r.restarts[0].startswith("time went back from 500.250 s to 0.250 s: resetting")
    assert r.frame(0.5, wall) is not None  # and on from there
    assert r.guard.restarts == 1


def test_a_genuine_source_in_the_far_past_of_the_wall_clock_recovers_from_poison() -> None:
    # Sim stamps read without use_sim_time: the future rule cannot refuse the bad set, but
    # the next genuine one resets instead of being dropped forever.
    wall = 1.7e9
    r = Recorder()
    assert r.frame(10.0, wall) is not None
    assert r.frame(10.0 + 1e6, wall) is not None
    assert r.frame(10.25, wall) is not None
    assert r.guard.restarts == 1 and not r.refused


def test_small_reorderings_are_dropped_as_before_without_a_reset() -> None:
    r = Recorder(max_backwards=1.0)
    assert r.frame(5.0, 5.0) is not None
    stale = round(4.25 * NS)
    assert r.guard.add("depth", stale, "late", round(5.0 * NS)) == []
    assert len(r.discarded) == 1 and "arrived after a newer complete frame" in r.discarded[0]
    exact = round(4.0 * NS)  # exactly max_backwards old: still a reordering
    assert r.guard.add("pose", exact, "late", round(5.0 * NS)) == []
    assert len(r.discarded) == 2 and not r.restarts
    assert r.sync.newest_complete == 5 * NS
    # One nanosecond more is a restart.
    assert r.guard.add("pose", exact - 1, "x", round(5.0 * NS)) == []
    assert r.guard.restarts == 1 and r.sync.newest_complete is None


def test_negative_stamps_and_reset() -> None:
    r = Recorder()
    assert r.guard.add("depth", -1, "x", NS) == []
    assert r.guard.refused == 1 and "before the epoch" in r.refused[0]
    assert r.frame(1.0, 1.0) is not None
    r.guard.reset()
    assert r.sync.newest_complete is None
    assert r.frame(1.0, 1.0) is not None  # the same stamp again after a clear
    assert not r.restarts


def test_callbacks_are_optional_and_config_is_checked() -> None:
    guard = StampGuard(StampSynchronizer(("a",)), StampGuardConfig())
    assert guard.add("a", 10 * NS, 1, NS) == [] and guard.refused == 1
    assert guard.add("a", NS, 1, NS) == [{"a": 1}]
    assert guard.add("a", 100 * NS, 2, 0) == [{"a": 2}]
    assert guard.add("a", NS, 3, 0) == [{"a": 3}] and guard.restarts == 1
    for bad in ((0.0, 1.0), (1.0, -1.0), (float("nan"), 1.0)):
        with pytest.raises(ValueError):
            StampGuardConfig(*bad)
