"""SQLite persistence of the memory: each camera frame's inserts and merges, and every other
change (a removal, a discount), is one transaction.

Journal: WAL. ``synchronous`` defaults to FULL. In WAL mode both FULL and NORMAL keep the
database consistent after SIGKILL or power loss, and both keep every committed
transaction after SIGKILL (the WAL is in the OS page cache when COMMIT returns). Only FULL
also keeps the last commits through a power cut, because it fsyncs the WAL at every
commit; NORMAL may roll them back. A frame's writes go in one transaction
(:meth:`MemoryDB.batch`), so one fsync a frame is affordable (see benchmarks/bench_memory.py)
and FULL is the default.

Schema (version :data:`SCHEMA_VERSION`): ``meta(key, value)`` holds ``schema_version`` and
``next_id`` (the entry-id counter, so ids are deterministic across runs); ``entries`` one
row per entry with its scene key (scene/floor group), its label evidence as a JSON list of
[label, weight] pairs (first seen first), extent and scene views (float32 histograms
back to back); ``crops`` the image buffer as PNG blobs keyed by (entry id, crop sequence
number, see :class:`MemoryEntry.crops_total`).

Version 1 files (no ``schema_version``, one label per entry) are migrated in place when
opened, in one transaction: the entry's label becomes its only evidence (weight C ×
observations), its histogram its only view, its extent unknown (0). A file written by a
newer version is refused with :class:`SchemaError`, never misread.
"""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

import cv2
import numpy as np

from oval_ros.memory.entry import Crop, MemoryEntry

SCHEMA_VERSION = 2


class SchemaError(RuntimeError):
    """The file's schema is not one this version can read."""


_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS entries (
    id INTEGER PRIMARY KEY, scene_key TEXT NOT NULL, label TEXT NOT NULL,
    raw_label TEXT NOT NULL, x REAL NOT NULL, y REAL NOT NULL, z REAL NOT NULL,
    hist BLOB NOT NULL, hist_shape TEXT NOT NULL, confidence REAL NOT NULL,
    first_seen REAL NOT NULL, last_seen REAL NOT NULL, observations INTEGER NOT NULL,
    crops_total INTEGER NOT NULL, labels TEXT NOT NULL DEFAULT '[]',
    extent REAL NOT NULL DEFAULT 0, extent_views INTEGER NOT NULL DEFAULT 0,
    position_weight REAL NOT NULL DEFAULT 0, views BLOB NOT NULL DEFAULT x'',
    rejections INTEGER NOT NULL DEFAULT 0);
CREATE INDEX IF NOT EXISTS entries_scene ON entries(scene_key);
CREATE TABLE IF NOT EXISTS crops (
    entry_id INTEGER NOT NULL REFERENCES entries(id) ON DELETE CASCADE,
    seq INTEGER NOT NULL, png BLOB NOT NULL, PRIMARY KEY (entry_id, seq));
"""
_V2_COLUMNS = (
    ("labels", "TEXT NOT NULL DEFAULT '[]'"), ("extent", "REAL NOT NULL DEFAULT 0"),
    ("extent_views", "INTEGER NOT NULL DEFAULT 0"),
    ("position_weight", "REAL NOT NULL DEFAULT 0"), ("views", "BLOB NOT NULL DEFAULT x''"),
    ("rejections", "INTEGER NOT NULL DEFAULT 0"),
)
_ENTRY_COLUMNS = (
    "id, scene_key, label, raw_label, x, y, z, hist, hist_shape, confidence, "
    "first_seen, last_seen, observations, crops_total, labels, extent, extent_views, "
    "position_weight, views, rejections"
)

# An upsert, not INSERT OR REPLACE: REPLACE deletes the old row and would cascade its crops.
_UPSERT = ", ".join(f"{c}=excluded.{c}" for c in _ENTRY_COLUMNS.split(", ")[1:])


def encode_png(crop: Crop) -> bytes:
    """RGB crop → PNG bytes."""
    ok, buf = cv2.imencode(".png", cv2.cvtColor(crop, cv2.COLOR_RGB2BGR))
    if not ok:
        raise ValueError("PNG encoding failed")
    return buf.tobytes()


def decode_png(data: bytes) -> Crop:
    """PNG bytes → RGB crop."""
    bgr = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ValueError("PNG decoding failed")
    return np.asarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), np.uint8)


class MemoryDB:
    """The memory's SQLite file (path a parameter; ":memory:" for a throw-away one)."""

    def __init__(self, path: str | Path, synchronous: str = "FULL") -> None:
        if synchronous not in ("FULL", "NORMAL", "EXTRA"):
            raise ValueError(f"synchronous must be FULL, NORMAL or EXTRA, not {synchronous}")
        self.path = str(path)
        self._conn = sqlite3.connect(self.path, isolation_level=None)
        self._batch_depth = 0  # > 0 inside batch(): writes join its one transaction
        self._conn.execute("PRAGMA journal_mode=WAL")
        self._conn.execute(f"PRAGMA synchronous={synchronous}")
        self._conn.execute("PRAGMA foreign_keys=ON")
        self._prepare_schema()

    def _prepare_schema(self) -> None:
        """Create a new file, migrate a version-1 one, refuse a newer one."""
        tables = {r[0] for r in self._conn.execute(
            "SELECT name FROM sqlite_master WHERE type='table'")}
        version = 0
        if "meta" in tables:
            row = self._conn.execute(
                "SELECT value FROM meta WHERE key='schema_version'").fetchone()
            version = int(row[0]) if row else 1
        elif "entries" in tables:
            version = 1
        if version > SCHEMA_VERSION:
            self._conn.close()
            raise SchemaError(f"{self.path}: memory schema version {version} is newer than "
                              f"this OVAL's {SCHEMA_VERSION}; upgrade OVAL to read it")
        with self._transaction() as conn:
            if version == 1:
                self._migrate_v1(conn)
            else:
                # executescript would COMMIT first: run the statements one by one.
                for statement in filter(str.strip, _SCHEMA.split(";")):
                    conn.execute(statement)
            conn.execute("INSERT INTO meta (key, value) VALUES ('schema_version', ?) ON "
                         "CONFLICT(key) DO UPDATE SET value=excluded.value",
                         (str(SCHEMA_VERSION),))

    @staticmethod
    def _migrate_v1(conn: sqlite3.Connection) -> None:
        """Version 1 → 2: add the evidence columns and fill them from the single label."""
        conn.execute("CREATE TABLE IF NOT EXISTS meta "
                     "(key TEXT PRIMARY KEY, value TEXT NOT NULL)")
        for name, decl in _V2_COLUMNS:
            conn.execute(f"ALTER TABLE entries ADD COLUMN {name} {decl}")
        rows = conn.execute(
            "SELECT id, label, confidence, observations, hist FROM entries").fetchall()
        conn.executemany(
            "UPDATE entries SET labels=?, views=?, position_weight=? WHERE id=?",
            [(json.dumps([[label, conf * obs]]), hist, conf * obs, eid)
             for eid, label, conf, obs, hist in rows])

    @contextmanager
    def batch(self) -> Iterator[None]:
        """Every write inside is one transaction, committed (one WAL sync) at the end or
        rolled back whole when the block raises: a camera frame's inserts and merges."""
        with self._transaction():
            self._batch_depth += 1
            try:
                yield
            finally:
                self._batch_depth -= 1

    @contextmanager
    def _transaction(self) -> Iterator[sqlite3.Connection]:
        if self._batch_depth:  # the enclosing batch commits or rolls back
            yield self._conn
            return
        self._conn.execute("BEGIN IMMEDIATE")
        try:
            yield self._conn
        except BaseException:
            self._conn.execute("ROLLBACK")
            raise
        self._conn.execute("COMMIT")

    def next_id(self) -> int:
        """The next unused entry id (1 for a new database)."""
        row = self._conn.execute("SELECT value FROM meta WHERE key='next_id'").fetchone()
        return int(row[0]) if row else 1

    def _write(self, conn: sqlite3.Connection, entry: MemoryEntry, new_crops: int) -> None:
        conn.execute(
            f"INSERT INTO entries ({_ENTRY_COLUMNS}) VALUES ({', '.join('?' * 20)}) "
            "ON CONFLICT(id) DO UPDATE SET " + _UPSERT,
            (entry.id, entry.scene_key, entry.label, entry.raw_label,
             *(float(c) for c in entry.position[:3]),
             np.ascontiguousarray(entry.histogram, np.float32).tobytes(),
             ",".join(str(n) for n in entry.histogram.shape), float(entry.confidence),
             entry.first_seen, entry.last_seen, entry.observations, entry.crops_total,
             json.dumps([[k, w] for k, w in entry.labels.items()]), float(entry.extent),
             entry.extent_views, float(entry.position_weight),
             b"".join(np.ascontiguousarray(v, np.float32).tobytes() for v in entry.views),
             entry.rejections),
        )
        first_kept = entry.crops_total - len(entry.crops)
        conn.execute("DELETE FROM crops WHERE entry_id=? AND seq<?", (entry.id, first_kept))
        added = min(new_crops, len(entry.crops))
        conn.executemany(
            "INSERT OR REPLACE INTO crops (entry_id, seq, png) VALUES (?, ?, ?)",
            [(entry.id, entry.crops_total - added + k, encode_png(c))
             for k, c in enumerate(entry.crops[len(entry.crops) - added:])],
        )
        conn.execute(
            "INSERT INTO meta (key, value) VALUES ('next_id', ?) ON CONFLICT(key) "
            "DO UPDATE SET value=max(CAST(value AS INTEGER), CAST(excluded.value AS INTEGER))",
            (str(entry.id + 1),),
        )

    def insert(self, entry: MemoryEntry) -> None:
        """Commit a new entry with all its crops and advance the id counter."""
        with self._transaction() as conn:
            self._write(conn, entry, len(entry.crops))

    def update(self, entry: MemoryEntry, new_crops: int) -> None:
        """Commit a merged entry: its row, its ``new_crops`` newest crops, dropped ones out."""
        with self._transaction() as conn:
            self._write(conn, entry, new_crops)

    def delete(self, entry_id: int) -> None:
        """Commit the removal of one entry (its crops cascade)."""
        with self._transaction() as conn:
            conn.execute("DELETE FROM entries WHERE id=?", (entry_id,))

    def save_scene(self, scene_key: str, entries: Iterable[MemoryEntry]) -> None:
        """Replace the stored scene ``scene_key`` by ``entries`` in one transaction."""
        with self._transaction() as conn:
            conn.execute("DELETE FROM entries WHERE scene_key=?", (scene_key,))
            for e in entries:
                e.scene_key = scene_key
                self._write(conn, e, len(e.crops))

    def clear_scene(self, scene_key: str) -> int:
        """Delete every entry of one scene key; returns how many."""
        with self._transaction() as conn:
            cur = conn.execute("DELETE FROM entries WHERE scene_key=?", (scene_key,))
            return cur.rowcount

    def load_scene(self, scene_key: str) -> list[MemoryEntry]:
        """Every stored entry of one scene key, ordered by id, crops oldest first."""
        rows = self._conn.execute(
            f"SELECT {_ENTRY_COLUMNS} FROM entries WHERE scene_key=? ORDER BY id",
            (scene_key,),
        ).fetchall()
        crops: dict[int, list[Crop]] = {}
        for entry_id, png in self._conn.execute(
            "SELECT c.entry_id, c.png FROM crops c JOIN entries e ON e.id = c.entry_id "
            "WHERE e.scene_key=? ORDER BY c.entry_id, c.seq", (scene_key,)
        ):
            crops.setdefault(entry_id, []).append(decode_png(png))
        out = []
        for (eid, key, label, raw, x, y, z, hist, shape, conf, first, last, obs,
             total, labels, extent, extent_views, position_weight, views, rejections) in rows:
            dims = tuple(int(n) for n in shape.split(","))
            size = int(np.prod(dims))
            flat = np.frombuffer(views, np.float32)
            out.append(MemoryEntry(
                id=eid, label=label, position=np.array([x, y, z]),
                histogram=np.frombuffer(hist, np.float32).reshape(dims).copy(),
                confidence=conf, crops=crops.get(eid, []), first_seen=first,
                last_seen=last, observations=obs, scene_key=key, raw_label=raw,
                crops_total=total, labels={str(k): float(w) for k, w in json.loads(labels)},
                extent=extent, extent_views=extent_views, position_weight=position_weight,
                views=[flat[k: k + size].reshape(dims).copy()
                       for k in range(0, flat.size - size + 1, size)] if size else [],
                rejections=rejections,
            ))
        return out

    def scene_keys(self) -> list[str]:
        """The scene keys that have stored entries."""
        rows = self._conn.execute("SELECT DISTINCT scene_key FROM entries ORDER BY 1")
        return [r[0] for r in rows]

    def export_json(self, path: str | Path, scene_key: str | None = None) -> int:
        """Write the entries (without images) as a JSON list; returns how many."""
        where, args = ("WHERE e.scene_key=?", (scene_key,)) if scene_key else ("", ())
        rows = self._conn.execute(
            "SELECT e.id, e.scene_key, e.label, e.raw_label, e.x, e.y, e.z, e.confidence, "
            "e.first_seen, e.last_seen, e.observations, e.labels, e.extent, e.rejections, "
            "(SELECT count(*) FROM crops c WHERE c.entry_id = e.id) "
            f"FROM entries e {where} ORDER BY e.id", args,
        ).fetchall()
        keys = ("id", "scene_key", "label", "raw_label", "x", "y", "z", "confidence",
                "first_seen", "last_seen", "observations", "labels", "extent", "rejections",
                "crops")
        records = [dict(zip(keys, r, strict=True)) for r in rows]
        for record in records:
            record["labels"] = dict(json.loads(record["labels"]))
        Path(path).write_text(json.dumps(records, indent=1))
        return len(rows)

    def integrity_check(self) -> str:
        """``PRAGMA integrity_check``: "ok" for a sound file."""
        return str(self._conn.execute("PRAGMA integrity_check").fetchone()[0])

    def close(self) -> None:
        """Close the connection (the WAL is checkpointed by SQLite)."""
        self._conn.close()
