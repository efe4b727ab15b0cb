"""SQLite persistence: round trip, scenes, JSON export, SIGKILL mid-stream (no ROS)."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from oval_ros.detections import Detection
from oval_ros.geometry import CameraIntrinsics, camera_pose_matrix
from oval_ros.memory.entry import EntryConfig
from oval_ros.memory.persistence import MemoryDB, SchemaError, encode_png
from oval_ros.memory.store import MemoryConfig, MemoryStore

ROOT = Path(__file__).resolve().parents[1]
K = CameraIntrinsics(160, 120, 100.0, 100.0, 80.0, 60.0)


def frame(seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 256, (120, 160, 3), dtype=np.uint8)
    return rgb, np.full((120, 160), 1.5, np.float32)


def fill(store: MemoryStore, frames: int) -> None:
    for k in range(frames):
        rgb, depth = frame(k)
        dets = [Detection("cup", 0.9, (10, 10, 50, 40)), Detection("green desk", 0.8,
                                                                    (60, 30, 150, 110))]
        store.insert_detections(rgb, depth, K, camera_pose_matrix(0.0, 0.0, 0.0, 1.0, 0.0),
                                dets, float(k))


def test_round_trip_restores_every_field(tmp_path: Path) -> None:
    db = tmp_path / "mem.db"
    store = MemoryStore(db_path=db, scene_key="flat/0")
    fill(store, 4)
    before = store.entries()
    store.close()
    again = MemoryStore(db_path=db, scene_key="flat/0")
    after = again.entries()
    assert [e.id for e in after] == [e.id for e in before] == [1, 2]
    for a, b in zip(before, after, strict=True):
        assert (a.label, a.raw_label, a.scene_key, a.observations, a.crops_total) == (
            b.label, b.raw_label, b.scene_key, b.observations, b.crops_total)
        assert (a.confidence, a.first_seen, a.last_seen) == (b.confidence, b.first_seen,
                                                             b.last_seen)
        np.testing.assert_array_equal(a.position, b.position)
        np.testing.assert_array_equal(a.histogram, b.histogram)
        assert len(a.crops) == len(b.crops) == 4
        for ca, cb in zip(a.crops, b.crops, strict=True):
            np.testing.assert_array_equal(ca, cb)  # PNG is lossless
    assert [e.id for e in again.query("desk").entries] == [2]
    fill(again, 1)  # a new instance elsewhere would get id 3: the counter persisted
    assert again.next_id == 3
    again.close()


def test_buffer_trimming_is_persisted(tmp_path: Path) -> None:
    db = tmp_path / "mem.db"
    store = MemoryStore(MemoryConfig(entry=EntryConfig(buffer_size=3)), db_path=db)
    fill(store, 6)
    store.close()
    conn = sqlite3.connect(db)
    rows = conn.execute("SELECT entry_id, seq FROM crops ORDER BY entry_id, seq").fetchall()
    assert rows == [(1, 3), (1, 4), (1, 5), (2, 3), (2, 4), (2, 5)]
    conn.close()


def test_scene_keys_load_save_clear_and_remove(tmp_path: Path) -> None:
    db = tmp_path / "mem.db"
    store = MemoryStore(db_path=db, scene_key="a")
    fill(store, 1)
    assert store.load_scene("b") == 0
    fill(store, 1)
    assert [e.id for e in store.entries()] == [3, 4]
    assert store.db is not None and store.db.scene_keys() == ["a", "b"]
    assert store.load_scene("a") == 2 and [e.id for e in store.entries()] == [1, 2]
    assert store.remove(1)
    store.save_scene()
    assert store.clear_scene("b") == 2
    store.close()
    again = MemoryStore(db_path=db, scene_key="a")
    assert [e.id for e in again.entries()] == [2]
    assert again.load_scene("b") == 0
    assert again.clear_scene() == 0
    again.close()


def test_export_json(tmp_path: Path) -> None:
    store = MemoryStore(db_path=tmp_path / "mem.db", scene_key="s1")
    fill(store, 2)
    assert store.db is not None
    assert store.db.export_json(tmp_path / "mem.json") == 2
    rows = json.loads((tmp_path / "mem.json").read_text())
    assert [(r["id"], r["label"], r["observations"], r["crops"]) for r in rows] == [
        (1, "cup", 2, 2), (2, "green desk", 2, 2)]
    assert rows[0]["scene_key"] == "s1" and rows[0]["x"] == pytest.approx(1.5)
    assert store.db.export_json(tmp_path / "none.json", scene_key="other") == 0
    store.close()


def test_synchronous_setting_is_checked(tmp_path: Path) -> None:
    db = MemoryDB(tmp_path / "a.db", synchronous="NORMAL")
    assert db.integrity_check() == "ok"
    db.close()
    with pytest.raises(ValueError):
        MemoryDB(tmp_path / "b.db", synchronous="OFF")


WRITER = textwrap.dedent("""
    import sys
    import numpy as np
    from oval_ros.detections import Detection
    from oval_ros.geometry import CameraIntrinsics, camera_pose_matrix
    from oval_ros.memory.store import MemoryStore
    store = MemoryStore(db_path=sys.argv[1], scene_key="kill")
    k = CameraIntrinsics(160, 120, 100.0, 100.0, 80.0, 60.0)
    rng = np.random.default_rng(0)
    for i in range(100000):
        rgb = rng.integers(0, 256, (120, 160, 3), dtype=np.uint8)
        depth = np.full((120, 160), 1.5, np.float32)
        # Cameras 10 m apart: every detection is a new entry.
        pose = camera_pose_matrix(10.0 * i, 0.0, 0.0, 1.0, 0.0)
        dets = [Detection(f"object {j}", 0.9, (10 + 20 * j, 10, 40 + 20 * j, 60))
                for j in range(3)]
        for out in store.insert_detections(rgb, depth, k, pose, dets, float(i)):
            print(out.entry_id, flush=True)
""")


def test_sigkill_mid_stream_keeps_every_committed_entry(tmp_path: Path) -> None:
    db = tmp_path / "kill.db"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(db)], stdout=subprocess.PIPE,
                            text=True, env=env)
    assert proc.stdout is not None
    committed = [int(proc.stdout.readline()) for _ in range(40)]
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    committed += [int(line) for line in proc.stdout.read().split()]
    assert committed == list(range(1, len(committed) + 1))
    check = MemoryDB(db)
    assert check.integrity_check() == "ok"
    check.close()
    store = MemoryStore(db_path=db, scene_key="kill")
    ids = {e.id for e in store.entries()}
    assert set(committed) <= ids
    assert all(len(e.crops) == 1 for e in store.entries())
    # Restarted, the counter continues after the last committed id.
    assert store.next_id == max(ids) + 1
    store.close()


# --- schema versions and the evidence fields -----------------------------------------

V1_SCHEMA = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE entries (
    id INTEGER PRIMARY KEY, scene_key TEXT NOT NULL, label TEXT NOT NULL,
    raw_label TEXT NOT NULL, x REAL NOT NULL, y REAL NOT NULL, z REAL NOT NULL,
    hist BLOB NOT NULL, hist_shape TEXT NOT NULL, confidence REAL NOT NULL,
    first_seen REAL NOT NULL, last_seen REAL NOT NULL, observations INTEGER NOT NULL,
    crops_total INTEGER NOT NULL);
CREATE TABLE crops (
    entry_id INTEGER NOT NULL REFERENCES entries(id) ON DELETE CASCADE,
    seq INTEGER NOT NULL, png BLOB NOT NULL, PRIMARY KEY (entry_id, seq));
"""


def v1_histogram(seed: int) -> np.ndarray:
    h = np.random.default_rng(seed).random((8, 8, 4)).astype(np.float32)
    return h / h.sum()


def test_version_1_file_is_migrated_in_place(tmp_path: Path) -> None:
    db = tmp_path / "v1.db"
    conn = sqlite3.connect(db)
    conn.executescript(V1_SCHEMA)
    conn.execute("INSERT INTO meta VALUES ('next_id', '4')")
    rows = [  # id, scene, label, raw, x, y, z, seed, C, first, last, observations
        (1, "default", "cup", "Cups", 1.0, 2.0, 0.5, 1, 0.8, 1.0, 5.0, 3),
        (2, "default", "green desk", "green desk", -1.5, 0.25, 0.7, 2, 0.5, 2.0, 2.0, 1),
        (3, "other", "sofa", "sofa", 4.0, 4.0, 0.4, 3, 0.9, 3.0, 9.0, 7),
    ]
    crop = np.full((4, 6, 3), 120, np.uint8)
    for eid, key, label, raw, x, y, z, seed, c, first, last, obs in rows:
        conn.execute("INSERT INTO entries VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                     (eid, key, label, raw, x, y, z, v1_histogram(seed).tobytes(), "8,8,4", c,
                      first, last, obs, 1))
        conn.execute("INSERT INTO crops VALUES (?, 0, ?)", (eid, encode_png(crop)))
    conn.commit()
    conn.close()

    store = MemoryStore(db_path=db)
    entries = store.entries()
    assert [e.id for e in entries] == [1, 2]
    for e, (eid, key, label, raw, x, y, z, seed, c, first, last, obs) in zip(
            entries, rows[:2], strict=True):
        assert (e.id, e.scene_key, e.label, e.raw_label) == (eid, key, label, raw)
        np.testing.assert_array_equal(e.position, [x, y, z])
        np.testing.assert_array_equal(e.histogram, v1_histogram(seed))
        assert (e.confidence, e.first_seen, e.last_seen, e.observations) == (c, first, last,
                                                                             obs)
        assert e.labels == {label: pytest.approx(c * obs)}
        assert len(e.views) == 1
        np.testing.assert_array_equal(e.views[0], v1_histogram(seed))
        assert (e.extent, e.extent_views, e.rejections) == (0.0, 0, 0)
        assert len(e.crops) == 1
        np.testing.assert_array_equal(e.crops[0], crop)
    assert [e.id for e in store.query("desk").entries] == [2]
    assert store.next_id == 4
    assert store.load_scene("other") == 1 and store.entries()[0].labels == {
        "sofa": pytest.approx(0.9 * 7)}
    store.close()
    conn = sqlite3.connect(db)
    meta = dict(conn.execute("SELECT key, value FROM meta").fetchall())
    conn.close()
    assert meta == {"next_id": "4", "schema_version": "2"}
    # Opened again, the file is version 2 and reads the same.
    again = MemoryStore(db_path=db)
    assert [(e.id, e.labels) for e in again.entries()] == [
        (1, {"cup": pytest.approx(2.4)}), (2, {"green desk": pytest.approx(0.5)})]
    again.close()


def test_newer_schema_is_refused(tmp_path: Path) -> None:
    db = tmp_path / "v3.db"
    conn = sqlite3.connect(db)
    conn.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
    conn.execute("INSERT INTO meta VALUES ('schema_version', '3')")
    conn.commit()
    conn.close()
    with pytest.raises(SchemaError, match="version 3"):
        MemoryDB(db)
    with pytest.raises(SchemaError, match="version 3"):
        MemoryStore(db_path=db)
    conn = sqlite3.connect(db)  # untouched
    assert conn.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone() == (
        "3",)
    conn.close()


def view_frame(k: int) -> tuple[np.ndarray, np.ndarray]:
    """Half of the frame the same noise, the other half a colour of its own: every frame
    is a new scene view (Sim ≈ 0.5 < novel_view) of the same place."""
    rgb, depth = frame(0)
    rgb[:, 80:] = ((40 * k) % 256, 200 - 30 * k, 90)
    return rgb, depth


def test_evidence_extent_views_and_rejections_round_trip(tmp_path: Path) -> None:
    db = tmp_path / "mem.db"
    store = MemoryStore(db_path=db)
    pose = camera_pose_matrix(0.0, 0.0, 0.0, 1.0, 0.0)
    for k, label in enumerate(["cup", "vase", "cup", "mug"]):
        rgb, depth = view_frame(k)
        [out] = store.insert_detections(rgb, depth, K, pose,
                                        [Detection(label, 0.9, (10, 10, 50, 40))], float(k))
        assert out.entry_id == 1
    assert store.reject(1, "vase") == ["vase"]
    [before] = store.entries()
    assert set(before.labels) == {"cup", "mug"} and before.rejections == 1
    assert before.extent > 0.0 and before.extent_views == 4 and len(before.views) == 4
    store.close()
    again = MemoryStore(db_path=db)
    [after] = again.entries()
    assert after.labels == before.labels
    assert list(after.labels) == list(before.labels)  # first seen first
    assert (after.label, after.extent, after.extent_views, after.rejections) == (
        before.label, before.extent, before.extent_views, before.rejections)
    assert after.position_weight == before.position_weight
    assert len(after.views) == len(before.views)
    for a, b in zip(after.views, before.views, strict=True):
        np.testing.assert_array_equal(a, b)
    assert again.query("vase").entries == []
    assert [e.id for e in again.query("cup", ["mug"]).entries] == [1]
    again.close()
