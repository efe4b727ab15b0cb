"""A subscriber's copy of the memory from snapshots and changes in any order."""

from __future__ import annotations

import numpy as np
import pytest

from oval_ros.memory.entry import MemoryEntry
from oval_ros.memory.feed import MemoryFeed, MemoryUpdate


def entry(entry_id: int, label: str = "cup") -> MemoryEntry:
    return MemoryEntry(id=entry_id, label=label, position=np.zeros(3),
                       histogram=np.zeros(8, np.float32), confidence=0.5)


def snap(rev: int, ids: list[int], session: int = 7, stamp: int = 0) -> MemoryUpdate:
    return MemoryUpdate(session, rev, True, stamp or rev, tuple(entry(i) for i in ids))


def change(rev: int, ids: list[int], removed: tuple[int, ...] = (), session: int = 7,
           label: str = "cup") -> MemoryUpdate:
    return MemoryUpdate(session, rev, False, rev, tuple(entry(i, label) for i in ids), removed)


def test_changes_in_order_after_a_snapshot() -> None:
    feed = MemoryFeed()
    assert not feed.synced and feed.offer(change(1, [1])) == []  # no snapshot yet: held
    assert [u.revision for u in feed.offer(snap(0, []))] == [0, 1]
    assert sorted(feed.entries) == [1] and feed.synced and feed.stamp == 1
    feed.offer(MemoryUpdate(7, 2, False, 0, ()))  # the simulator restarted: stamps go back
    assert feed.stamp == 0
    feed.offer(change(3, [2]))
    feed.offer(change(4, [2], removed=(1,), label="mug"))
    assert sorted(feed.entries) == [2] and feed.entries[2].label == "mug"
    assert feed.revision == 4 and feed.stamp == 4


def test_early_changes_wait_for_the_gap_and_old_ones_are_ignored() -> None:
    feed = MemoryFeed()
    feed.offer(snap(5, [1]))
    assert feed.offer(change(7, [3])) == [] and 3 not in feed.entries
    assert [u.revision for u in feed.offer(change(6, [2]))] == [6, 7]
    assert sorted(feed.entries) == [1, 2, 3]
    assert feed.offer(change(6, [9])) == [] and feed.offer(snap(6, [])) == []
    # A snapshot ahead of the copy replaces it; the changes it holds are not re-applied.
    feed.offer(change(10, [4]))
    assert [u.revision for u in feed.offer(snap(9, [1]))] == [9, 10]
    assert sorted(feed.entries) == [1, 4]


def test_a_restarted_memory_node_is_a_new_session() -> None:
    feed = MemoryFeed()
    feed.offer(snap(40, [1, 2]))
    assert feed.offer(change(1, [5], session=8)) == [], "the new session's snapshot first"
    applied = feed.offer(snap(0, [1], session=8, stamp=3))
    assert [u.revision for u in applied] == [0, 1] and sorted(feed.entries) == [1, 5]
    assert feed.session == 8 and feed.stamp == 1  # the newest applied: time may go back


def test_pending_changes_are_bounded() -> None:
    feed = MemoryFeed(max_pending=2)
    feed.offer(snap(0, []))
    for rev in (3, 4, 5):
        feed.offer(change(rev, [rev]))
    assert feed.dropped == 1
    with pytest.raises(ValueError):
        MemoryFeed(max_pending=0)
