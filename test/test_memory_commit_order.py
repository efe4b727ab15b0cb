"""Commit, then publish (issue 27): what a memory store shows is what its database holds,
after every call, even when a commit fails (no ROS).

A memory node SIGKILLed after a snapshot came back without the snapshot's newest entry.
Inserts and merges were committed before the node published them; the entry had been
absorbed by a later frame (a detection that spans two entries of one earlier frame merges
them), its removal published on memory/changes only. The first test shows that sequence:
the last snapshot alone is not the memory, the snapshot and the changes after it are.
"""

from __future__ import annotations

import sqlite3
from pathlib import Path

import numpy as np
import pytest

from oval_ros.detections import Detection
from oval_ros.geometry import CameraIntrinsics, camera_pose_matrix
from oval_ros.memory.entry import MemoryEntry
from oval_ros.memory.persistence import MemoryDB
from oval_ros.memory.store import MemoryStore

K = CameraIntrinsics(160, 120, 100.0, 100.0, 80.0, 60.0)
POSE = camera_pose_matrix(0.0, 0.0, 0.0, 1.0, 0.0)
RGB = np.random.default_rng(0).integers(0, 256, (120, 160, 3), dtype=np.uint8)
DEPTH = np.full((120, 160), 1.5, np.float32)
# Two cups side by side in one frame: two entries (two boxes in one image are two objects).
APART = [Detection("cup", 0.9, (40, 40, 60, 60)), Detection("cup", 0.9, (62, 40, 82, 60))]
# One box over both, a frame later: merged into the first, which absorbs the second.
SPANNING = [Detection("cup", 0.9, (40, 40, 82, 60))]


class FailingDB(MemoryDB):
    """A database whose ``fail_at``-th write (insert, update or delete) fails to commit."""

    def __init__(self, path: Path, fail_at: int) -> None:
        super().__init__(path)
        self.fail_at, self.writes = fail_at, 0

    def _count(self) -> None:
        self.writes += 1
        if self.writes == self.fail_at:
            raise sqlite3.OperationalError("disk I/O error (injected)")

    def insert(self, entry: MemoryEntry) -> None:
        self._count()
        super().insert(entry)

    def update(self, entry: MemoryEntry, new_crops: int) -> None:
        self._count()
        super().update(entry, new_crops)

    def delete(self, entry_id: int) -> None:
        self._count()
        super().delete(entry_id)


def state(entries: list[MemoryEntry]) -> dict[int, tuple[object, ...]]:
    """What a subscriber or a restart sees of each entry."""
    return {e.id: (e.observations, e.crops_total, e.rejections, sorted(e.labels.items()),
                   tuple(np.round(e.position, 9))) for e in entries}


def test_an_absorbed_entry_leaves_the_last_snapshot_but_its_removal_is_published(
    tmp_path: Path
) -> None:
    store = MemoryStore(db_path=tmp_path / "m.db")
    store.insert_detections(RGB, DEPTH, K, POSE, APART, 0.0)
    snapshot = store.take_changes()  # the first publication is a whole memory
    assert snapshot.reset and [e.id for e in snapshot.changed] == [1, 2]
    [fate] = store.insert_detections(RGB, DEPTH, K, POSE, SPANNING, 1.0)
    assert fate.entry_id == 1 and "absorbed [2]" in fate.reason
    changes = store.take_changes()
    assert changes.removed == (2,) and [e.id for e in changes.changed] == [1]
    store.close()
    stored = MemoryDB(tmp_path / "m.db").load_scene("default")  # what a restart loads
    assert [e.id for e in stored] == [1]  # the snapshot's newest entry is gone, rightly
    copy = {e.id for e in snapshot.changed} - set(changes.removed)
    assert copy == {e.id for e in stored}


class Subscriber:
    """A copy of the memory kept from the store's publications, as the node makes them
    after each call (the whole memory when the journal says reset)."""

    def __init__(self, store: MemoryStore) -> None:
        self.store, self.copy = store, state([])

    def publish(self) -> None:
        changes = self.store.take_changes()
        if changes.reset:
            self.copy = {}
        for entry_id in changes.removed:
            del self.copy[entry_id]
        self.copy.update(state(list(changes.changed)))


def scenario(store: MemoryStore, subscriber: Subscriber) -> None:
    """Every write path, each call published: inserts, a merge with an absorption, a
    rejection, a removal."""
    store.insert_detections(RGB, DEPTH, K, POSE, APART, 0.0)
    subscriber.publish()
    store.insert_detections(RGB, DEPTH, K, POSE, SPANNING, 1.0)
    subscriber.publish()
    assert store.reject(1, "cup") == ["cup"]
    subscriber.publish()
    store.insert_detections(RGB, DEPTH, K, camera_pose_matrix(10.0, 0.0, 0.0, 1.0, 0.0),
                            APART[:1], 2.0)
    subscriber.publish()
    assert store.remove(1)
    subscriber.publish()


def test_the_scenario_writes_through_every_path(tmp_path: Path) -> None:
    db = FailingDB(tmp_path / "m.db", fail_at=0)
    store = MemoryStore()
    store.db = db
    subscriber = Subscriber(store)
    scenario(store, subscriber)
    # Inserts 1, 2; the merge's delete of 2 and update of 1; the rejection; insert 3; the
    # removal of 1.
    assert db.writes == 7
    assert subscriber.copy == state(store.entries()) == state(db.load_scene("default"))
    assert [e.id for e in store.entries()] == [3]


@pytest.mark.parametrize("fail_at", range(1, 8))
def test_a_failed_commit_never_leaves_an_uncommitted_change_shown(
    tmp_path: Path, fail_at: int
) -> None:
    db = FailingDB(tmp_path / "m.db", fail_at)
    store = MemoryStore()
    store.db = db
    subscriber = Subscriber(store)
    with pytest.raises(sqlite3.OperationalError, match="injected"):
        scenario(store, subscriber)
    committed = state(db.load_scene("default"))
    assert state(store.entries()) == committed
    subscriber.publish()  # the node's next publication
    assert subscriber.copy == committed
    # The counter continues after the last committed id: ids stay deterministic.
    assert store.next_id == db.next_id()
    # A restart (another connection) loads what the store shows.
    restarted = MemoryStore(db_path=tmp_path / "m.db")
    assert state(restarted.entries()) == state(store.entries())
    restarted.close()
    db.close()


def test_a_frame_is_one_transaction(tmp_path: Path) -> None:
    db = MemoryDB(tmp_path / "m.db")
    statements: list[str] = []
    db._conn.set_trace_callback(statements.append)
    store = MemoryStore()
    store.db = db
    store.insert_detections(RGB, DEPTH, K, POSE, APART, 0.0)  # two inserts
    store.insert_detections(RGB, DEPTH, K, POSE, SPANNING, 1.0)  # a merge and a delete
    assert statements.count("COMMIT") == 2  # one WAL sync per frame, not one per write
    assert state(store.entries()) == state(db.load_scene("default"))


def test_a_failure_inside_a_frame_keeps_none_of_its_writes(tmp_path: Path) -> None:
    db = FailingDB(tmp_path / "m.db", fail_at=2)  # the frame's second insert
    store = MemoryStore()
    store.db = db
    with pytest.raises(sqlite3.OperationalError, match="injected"):
        store.insert_detections(RGB, DEPTH, K, POSE, APART, 0.0)
    assert db.load_scene("default") == [] and store.entries() == []
    assert store.next_id == db.next_id() == 1
