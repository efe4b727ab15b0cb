"""Synchronisation of several streams to a pivot: exact (slop 0) and approximate."""

from __future__ import annotations

from typing import Any

import pytest

from oval_ros.sync import StampSynchronizer


def test_complete_sets_are_delivered_once_and_stale_ones_discarded() -> None:
    why: list[str] = []
    sync = StampSynchronizer(("a", "b"), max_pending=2, on_discard=why.append)
    assert sync.add("a", 1, "a1") == []
    assert sync.add("a", 2, "a2") == []
    assert sync.add("b", 2, "b2") == [{"a": "a2", "b": "b2"}]
    assert sync.discarded == 1 and "frame 1" in why[0]  # 1 can never complete now
    assert sync.add("b", 1, "b1") == []  # late
    assert sync.discarded == 2
    for stamp in (3, 4, 5):
        sync.add("a", stamp, stamp)
    assert sync.discarded == 3  # only max_pending incomplete frames are kept
    assert sync.add("b", 5, "b5") == [{"a": 5, "b": "b5"}]
    sync.reset()
    assert sync.add("a", 1, "x") == [] and sync.add("b", 1, "y") == [{"a": "x", "b": "y"}]


def test_bad_construction_and_unknown_stream() -> None:
    with pytest.raises(ValueError):
        StampSynchronizer(())
    with pytest.raises(KeyError):
        StampSynchronizer(("a",)).add("z", 1, None)


def test_newest_complete_stamp() -> None:
    sync = StampSynchronizer(("a", "b"))
    assert sync.newest_complete is None
    sync.add("a", 0, 1)
    assert sync.newest_complete is None  # incomplete sets do not count
    sync.add("b", 0, 2)
    assert sync.newest_complete == 0  # stamp 0 is a real stamp, not "none yet"
    sync.add("a", 7, 1)
    sync.add("b", 7, 2)
    assert sync.newest_complete == 7
    sync.reset()
    assert sync.newest_complete is None


MS = 1_000_000
T0 = 1000 * MS  # stamps are >= 0 (the stamp guard refuses others)
STREAMS = ("depth", "rgb", "pose")


def approximate(slop: float = 0.03, **kwargs: Any) -> tuple[StampSynchronizer, list[str]]:
    why: list[str] = []
    return StampSynchronizer(STREAMS, on_discard=why.append, pivot="depth",
                             slop={"rgb": slop}, **kwargs), why


def test_exact_streams_in_any_order_give_the_same_sets_with_or_without_slop() -> None:
    # The stepped simulator's streams share stamps: a slop changes nothing there.
    for slop in (0.0, 0.03):
        sync, why = approximate(slop)
        out = []
        for k in range(5):
            t = 250 * MS * k
            order = ("rgb", "depth", "pose") if k % 2 else ("pose", "rgb", "depth")
            for stream in order:
                out += sync.add(stream, t, f"{stream}{k}")
        assert out == [{"depth": f"depth{k}", "rgb": f"rgb{k}", "pose": f"pose{k}"}
                       for k in range(5)], slop
        assert not why


def test_offsets_of_10_to_30_ms_match_the_nearest_item() -> None:
    sync, why = approximate()
    out = []
    for k, offset in enumerate((-10, 25, 30, -12)):
        t = T0 + 200 * MS * k
        out += sync.add("depth", t, k)
        out += sync.add("pose", t, k)  # interpolated to the depth stamp: exact
        out += sync.add("rgb", t + offset * MS, k)
    # A colour item before the depth stamp waits for a later one (a nearer one could come):
    # the next frame's colour decides it.
    assert [(s["depth"], s["rgb"]) for s in out] == [(0, 0), (1, 1), (2, 2)]
    assert sync.newest_complete == T0 + 400 * MS and not why
    out = sync.add("rgb", T0 + 800 * MS, "far")  # at or after frame 3: decided
    assert [(s["depth"], s["rgb"]) for s in out] == [(3, 3)]


def test_nearest_wins_and_each_item_is_used_once() -> None:
    sync, _ = approximate(slop=0.05)
    assert sync.add("pose", 100 * MS, "p") == []
    assert sync.add("rgb", 70 * MS, "far") == []
    assert sync.add("rgb", 95 * MS, "near") == []
    assert sync.add("depth", 100 * MS, "d") == []  # nothing at or after 100 ms yet
    assert sync.add("rgb", 140 * MS, "next") == [{"depth": "d", "rgb": "near", "pose": "p"}]
    # "next" (40 ms after 100) is still there for the next frame, and nearer than "last";
    # "far" is gone.
    sync.add("pose", 150 * MS, "p2")
    assert sync.add("depth", 150 * MS, "d2") == []
    assert sync.add("rgb", 191 * MS, "last") == [{"depth": "d2", "rgb": "next", "pose": "p2"}]
    assert sync.add("rgb", 70 * MS, "reordered") == [] and sync.discarded == 1


def test_beyond_the_slop_there_is_no_match() -> None:
    sync, why = approximate()
    sync.add("pose", 0, "p")
    sync.add("depth", 0, "d")
    assert sync.add("rgb", 31 * MS, "late") == []  # past frame 0 by more than the slop
    assert sync.discarded == 1 and "no item within the slop" in why[0]
    sync.add("pose", 40 * MS, "p1")
    assert sync.add("depth", 40 * MS, "d1") == []  # 31 ms is before it: a nearer may come
    assert sync.add("rgb", 80 * MS, "c2") == [{"depth": "d1", "rgb": "late", "pose": "p1"}]


def test_an_unmatched_set_is_discarded_when_the_window_is_full() -> None:
    sync, why = approximate(max_pending=2)
    for k in range(3):  # colour never comes; the poses come after their frame
        sync.add("depth", k * 100 * MS, k)
    assert sync.discarded == 1 and "the window is full" in why[0]


def test_the_window_emits_the_best_match_it_has_when_forced() -> None:
    sync, _ = approximate(max_age=0.5)
    sync.add("pose", T0, "p")
    sync.add("rgb", T0 - 20 * MS, "c")  # before the frame: a nearer colour might still come
    assert sync.add("depth", T0, "d") == []
    assert sync.add("pose", T0 + 600 * MS, "p1") == [{"depth": "d", "rgb": "c", "pose": "p"}]


def test_bounds_hold() -> None:
    sync, _ = approximate(max_pending=3, max_buffered=4)
    for k in range(100):
        sync.add("rgb", k * 1000 * MS, k)  # colour that no depth frame wants
        sync.add("depth", k * 1000 * MS + 500 * MS, k)
        assert len(sync._pivots) <= 3
        assert all(len(items) <= 4 for items in sync._items.values())


def test_bad_slop_and_pivot() -> None:
    with pytest.raises(ValueError):
        StampSynchronizer(("a", "b"), pivot="c")
    with pytest.raises(ValueError):
        StampSynchronizer(("a", "b"), slop={"a": 0.01})  # the pivot has no slop
    with pytest.raises(ValueError):
        StampSynchronizer(("a", "b"), slop=-0.01)
    with pytest.raises(ValueError):
        StampSynchronizer(("a", "b"), max_age=0.0)
