"""Benchmark of the open-semantic memory: insertion, query, footprint, database size.

Run from the repository root: ``PYTHONPATH=. python benchmarks/bench_memory.py``
(``--quick`` for fewer repetitions). Prints the machine and every figure.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import cv2
import numpy as np

from oval_ros.detections import Detection
from oval_ros.geometry import CameraIntrinsics, camera_pose_matrix
from oval_ros.goals.embedding import ConceptMatcher
from oval_ros.goals.labels import LabelPreprocessor
from oval_ros.goals.resolution import GoalResolver
from oval_ros.goals.synonyms import SynonymProvider
from oval_ros.memory.entry import MemoryEntry
from oval_ros.memory.matching import AssociationConfig, AssociationMode
from oval_ros.memory.query import LabelIndex, query
from oval_ros.memory.store import MemoryConfig, MemoryStore
from oval_ros.robot import DEFAULT_ROBOT

K = CameraIntrinsics.from_hfov(640, 480, DEFAULT_ROBOT.sensor.hfov)
NOUNS = ["chair", "desk", "cup", "sofa", "tv", "lamp", "bed", "sink", "toilet", "book",
         "plant", "vase", "bench", "oven", "fridge", "mirror", "towel", "pillow", "cabinet",
         "table"]
ADJECTIVES = ["", "red", "green", "wooden", "small", "large", "white", "black", "old",
              "modern"]


def machine() -> str:
    u = platform.uname()
    return (f"{u.system} {u.release} {u.machine}, processor '{platform.processor()}', "
            f"{os.cpu_count()} CPUs, Python {sys.version.split()[0]}, numpy "
            f"{np.__version__}, OpenCV {cv2.__version__}")


def textured_frame(rng: np.random.Generator) -> np.ndarray:
    """A 640×480 frame of blurred random blocks: every box holds texture for SIFT."""
    small = rng.integers(0, 256, (60, 80, 3), dtype=np.uint8)
    return cv2.GaussianBlur(cv2.resize(small, (640, 480), interpolation=cv2.INTER_NEAREST),
                            (3, 3), 0)


def detections(rng: np.random.Generator, n: int) -> list[Detection]:
    out = []
    for j in range(n):
        x0, y0 = int(rng.integers(0, 540)), int(rng.integers(0, 380))
        size = int(rng.integers(40, 100))
        label = f"{ADJECTIVES[j % 3]} {NOUNS[j % 10]}".strip()
        out.append(Detection(label, 0.8, (x0, y0, x0 + size, y0 + size)))
    return out


def object_depth(rng: np.random.Generator, dets: list[Detection]) -> np.ndarray:
    """A depth camera's view: a wall at 4.5 m, each box an object at 1-3.5 m (1 cm noise)."""
    depth = np.full((480, 640), 4.5, np.float32)
    for det in dets:
        x0, y0, x1, y1 = det.box
        d = float(rng.uniform(1.0, 3.5))
        depth[y0:y1, x0:x1] = d + rng.normal(0.0, 0.01, (y1 - y0, x1 - x0))
    return depth


def bench_insert(config: MemoryConfig, db: Path | None, frames: int, seed: int,
                 noise_depth: bool = False) -> float:
    """Mean ms per frame of 20 detections; the robot wanders a 2 m square (many matches).
    ``noise_depth``: every pixel an independent depth in 1-4 m (a worst case: every box's
    points spread over 3 m) instead of objects in front of a wall."""
    rng = np.random.default_rng(seed)
    store = MemoryStore(config, db_path=db)
    times = []
    for _ in range(frames):
        rgb = textured_frame(rng)
        pose = camera_pose_matrix(float(rng.uniform(0, 2)), float(rng.uniform(0, 2)),
                                  float(rng.uniform(-np.pi, np.pi)),
                                  DEFAULT_ROBOT.camera.height, 0.0)
        dets = detections(rng, 20)
        depth = (rng.uniform(1.0, 4.0, (480, 640)).astype(np.float32) if noise_depth
                 else object_depth(rng, dets))
        t = time.perf_counter()
        store.insert_detections(rgb, depth, K, pose, dets, 0.0)
        times.append(time.perf_counter() - t)
    store.close()
    return 1e3 * statistics.mean(times)


def synthetic_memory(n: int, seed: int) -> tuple[LabelIndex, dict[int, MemoryEntry]]:
    rng = np.random.default_rng(seed)
    index, entries = LabelIndex(), {}
    hist = np.full((8, 8, 4), 1.0 / 256, np.float32)
    for i in range(1, n + 1):
        label = f"{ADJECTIVES[int(rng.integers(10))]} {NOUNS[int(rng.integers(20))]}".strip()
        # Label evidence as the store keeps it: the label, sometimes a second wording.
        labels = {label: 1.0}
        if rng.random() < 0.3:
            labels[NOUNS[int(rng.integers(20))]] = 0.3
        entries[i] = MemoryEntry(i, label, rng.uniform(-20, 20, 3), hist,
                                 float(rng.uniform()), labels=labels)
        index.add_entry(entries[i])
    return index, entries


def bench_query(n: int, reps: int) -> tuple[float, float, int]:
    """(cold µs, warm median µs, hits) for "cup" + lexicon synonyms at n entries."""
    index, entries = synthetic_memory(n, seed=n)
    pre = LabelPreprocessor()
    syn = SynonymProvider().expand("cup").synonyms
    t = time.perf_counter()
    hits = len(query("cup", syn, index, entries, pre, position=(0.0, 0.0)).entries)
    cold = time.perf_counter() - t
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        query("cup", syn, index, entries, pre, position=(0.0, 0.0))
        times.append(time.perf_counter() - t)
    return 1e6 * cold, 1e6 * statistics.median(times), hits


def bench_unknown_query(n: int, reps: int) -> tuple[float, float, int]:
    """(cold ms, warm median µs, hits): what the memory node does for a goal no layer
    identifies: resolve it (the embedding is asked last), add the memory's labels the
    embedding finds similar, query. Cold includes loading the model's lexicon vectors."""
    index, entries = synthetic_memory(n, seed=n)
    pre = LabelPreprocessor()
    provider = SynonymProvider()
    resolver = GoalResolver(provider, ConceptMatcher(provider.lexicon.groups))
    labels = sorted(index.ids_by_label)

    def once() -> int:
        resolved = resolver.resolve("grey chesterfield")
        similar = resolver.similar_labels(resolved, labels)
        return len(query(resolved.goal, [*resolved.synonyms, *similar], index, entries, pre,
                         position=(0.0, 0.0)).entries)

    t = time.perf_counter()
    hits = once()
    cold = time.perf_counter() - t
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        once()
        times.append(time.perf_counter() - t)
    return 1e3 * cold, 1e6 * statistics.median(times), hits


def fill_distinct(store: MemoryStore, n: int, seed: int) -> None:
    """n new entries (cameras 10 m apart), one 100 px crop each."""
    rng = np.random.default_rng(seed)
    depth = np.full((480, 640), 2.0, np.float32)
    for i in range(n // 10):
        rgb = textured_frame(rng)
        pose = camera_pose_matrix(10.0 * i, 0.0, 0.0, DEFAULT_ROBOT.camera.height, 0.0)
        dets = [Detection(NOUNS[j], 0.9, (60 * j, 100, 60 * j + 100, 200)) for j in range(10)]
        store.insert_detections(rgb, depth, K, pose, dets, float(i))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer frames and repetitions")
    args = parser.parse_args()
    frames, reps = (10, 50) if args.quick else (40, 300)
    print("machine:", machine())

    print(f"\ninsertion, 20 detections per 640x480 frame, mean of {frames} frames:")
    with tempfile.TemporaryDirectory() as tmp:
        paper = MemoryConfig(association=AssociationConfig(mode=AssociationMode.PAPER),
                             use_feature_matching=False)
        no_match = MemoryConfig(use_feature_matching=False)
        print(f"  {'no feature matching, per-pixel random depth':44s} "
              f"{bench_insert(no_match, None, frames, 1, noise_depth=True):8.2f} ms/frame")
        cases = [
            ("no feature matching, no database", no_match, None),
            ("paper association, no matching, no database", paper, None),
            ("SIFT matching, no database", MemoryConfig(), None),
            ("SIFT matching, SQLite synchronous=FULL", MemoryConfig(), Path(tmp) / "a.db"),
            ("SIFT matching, SQLite synchronous=NORMAL", MemoryConfig(synchronous="NORMAL"),
             Path(tmp) / "b.db"),
        ]
        for name, config, db in cases:
            print(f"  {name:44s} {bench_insert(config, db, frames, seed=1):8.2f} ms/frame")

    print("\nquery 'cup' + lexicon synonyms, ranked by evidence share, confidence, distance:")
    for n in (100, 1000, 10000):
        cold, warm, hits = bench_query(n, reps)
        print(f"  {n:6d} entries: first {cold:8.1f} us, then median {warm:7.1f} us "
              f"({hits} hits)")

    print("\nquery of a goal no layer identifies ('grey chesterfield'): resolution with the"
          " embedding fallback, similar memory labels, query:")
    for n in (100, 1000, 10000):
        cold, warm, hits = bench_unknown_query(n, reps)
        print(f"  {n:6d} entries: first {cold:8.1f} ms, then median {warm:7.1f} us "
              f"({hits} hits)")

    print("\nfootprint of 1000 entries, one 100x100 crop (29.3 KiB) each; a full buffer of")
    print("N=5 crops adds 4 more crops per entry:")
    for name, config in [("entries only (matching off)", MemoryConfig(use_feature_matching=False)),
                         ("entries + SIFT descriptor cache", MemoryConfig())]:
        with tempfile.TemporaryDirectory() as tmp:
            tracemalloc.start()
            store = MemoryStore(config, db_path=Path(tmp) / "m.db")
            before = tracemalloc.get_traced_memory()[0]
            fill_distinct(store, 1000, seed=2)
            after = tracemalloc.get_traced_memory()[0]
            tracemalloc.stop()
            n = len(store.entries())
            store.close()
            size = sum(p.stat().st_size for p in Path(tmp).glob("m.db*"))
        print(f"  {name:32s} {(after - before) / n / 1024:6.1f} KiB per entry in RAM, "
              f"database {size / 1024 / 1024 * 1000 / n:.2f} MiB per 1k entries")


if __name__ == "__main__":
    main()
