"""The evaluator's memory-quality figures on a hand-built case (no ROS, no simulator)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from oval_ros.benchmark.memory_quality import (
    EntryView,
    MemoryQuality,
    QualityConfig,
    match_entries,
    memory_quality,
    names_category,
    object_distance_3d,
    seen_pixels,
    wrong_candidates,
)
from sim_bridge.world import ObjectInstance, Part

FRAME = 320 * 240  # the seen threshold: 200 px


def box_object(instance_id: int, category: str, centre: tuple[float, float, float],
               half: tuple[float, float, float], yaw: float = 0.0,
               shape: str = "box") -> ObjectInstance:
    part = Part(shape, centre, half, yaw, (0.5, 0.5, 0.5, 1.0))
    size = (2 * half[0], 2 * half[1], 2 * half[2])
    return ObjectInstance(instance_id, category, 1, 0, centre, yaw, size, "grey",
                          (0.5, 0.5, 0.5), (part,), None)


CUP = box_object(1, "cup", (1.0, 0.0, 0.5), (0.05, 0.05, 0.05))
CHAIR = box_object(2, "chair", (3.0, 0.0, 0.4), (0.25, 0.25, 0.4), yaw=math.pi / 4)
PLANT = box_object(3, "plant", (0.0, 4.0, 0.3), (0.2, 0.2, 0.3), shape="cylinder")
TV = box_object(4, "tv", (9.0, 9.0, 1.0), (0.5, 0.05, 0.3))
BED = box_object(5, "bed", (-5.0, -5.0, 0.3), (1.0, 0.8, 0.3))
OBJECTS = (CUP, CHAIR, PLANT, TV, BED)

ENTRIES = [
    EntryView(1, "coffee mug", (1.02, 0.0, 0.52)),  # inside the cup
    EntryView(2, "cup", (1.2, 0.0, 0.5)),  # 0.15 m from the cup: its duplicate
    EntryView(3, "table", (3.0, 0.1, 0.3)),  # inside the chair, wrong top label
    EntryView(4, "potted plant", (0.0, 4.3, 0.3)),  # 0.1 m outside the plant's radius
    EntryView(5, "vase", (20.0, 20.0, 1.0)),  # a phantom
    EntryView(6, "television", (9.0, 9.0, 1.4)),  # 0.1 m above the tv, which was not seen
]
MAX_PIXELS = {
    1: 500, 2: 300, 3: 250,
    4: 150,  # seen too little
    5: 5000,  # seen, never remembered
    99: 9000,  # not an object of this world: ignored
}


def test_matching_distances() -> None:
    assert object_distance_3d(CUP, (1.02, 0.0, 0.52)) == 0.0
    assert object_distance_3d(CUP, (1.2, 0.0, 0.5)) == pytest.approx(0.15)
    assert object_distance_3d(PLANT, (0.0, 4.3, 0.3)) == pytest.approx(0.1)
    assert object_distance_3d(TV, (9.0, 9.0, 1.4)) == pytest.approx(0.1)
    # The chair is turned 45°: (3.3, 0) lies outside its unrotated footprint but inside it.
    assert object_distance_3d(CHAIR, (3.3, 0.0, 0.4)) == 0.0
    assert object_distance_3d(CHAIR, (3.0, 0.5, 0.4)) == pytest.approx(
        0.5 - 0.25 * math.sqrt(2.0))
    assert match_entries(ENTRIES, OBJECTS) == {1: 1, 2: 1, 3: 2, 4: 3, 5: None, 6: 4}
    assert match_entries(ENTRIES[1:2], OBJECTS, QualityConfig(match_distance=0.1)) == {2: None}


def test_memory_quality_figures() -> None:
    q = memory_quality(ENTRIES, OBJECTS, MAX_PIXELS, FRAME)
    # Seen: cup, chair, plant, bed (the tv's 150 px < 200, id 99 unknown). Matched: cup
    # (twice), chair, plant, tv. Named right: coffee mug, cup, potted plant, television.
    assert q == MemoryQuality(
        entries=6, seen_objects=4, matched_objects=4,
        entries_per_seen_object=6 / 4, entries_per_matched_object=5 / 4,
        label_purity=4 / 5, recall=3 / 4, phantoms=1,
    )
    assert q.to_dict()["entries_per_seen_object"] == 1.5
    # The threshold is a fraction of the frame: at 640x480 (800 px) only the bed is seen.
    assert memory_quality(ENTRIES, OBJECTS, MAX_PIXELS, 4 * FRAME).seen_objects == 1


def test_undefined_ratios_are_nan() -> None:
    q = memory_quality([], OBJECTS, {}, FRAME)
    assert (q.entries, q.seen_objects, q.matched_objects, q.phantoms) == (0, 0, 0, 0)
    for value in (q.entries_per_seen_object, q.entries_per_matched_object, q.label_purity,
                  q.recall):
        assert math.isnan(value)
    only_phantom = memory_quality(ENTRIES[4:5], OBJECTS, MAX_PIXELS, FRAME)
    assert (only_phantom.phantoms, only_phantom.recall) == (1, 0.0)
    assert math.isnan(only_phantom.label_purity)


def test_wrong_candidates() -> None:
    # A "cup" query returning the two cup entries, the chair called a table, the phantom.
    assert wrong_candidates([ENTRIES[0], ENTRIES[1], ENTRIES[2], ENTRIES[4]], "cup",
                            OBJECTS) == 2
    assert wrong_candidates(ENTRIES[:2], "cup", OBJECTS) == 0
    assert wrong_candidates([], "cup", OBJECTS) == 0


def test_names_category() -> None:
    assert names_category("coffee mug", "cup")
    assert names_category("Cups", "cup")
    assert names_category("white cup", "cup")
    assert not names_category("cupboard", "cup")
    assert not names_category("cup holder", "cup")
    assert not names_category("", "cup")


def test_seen_pixels_keeps_the_most_per_instance() -> None:
    counts = np.zeros(0, np.int64)
    seg = np.array([[-1, -2, 3], [3, 1, -3]], np.int32)
    counts = seen_pixels(counts, seg)
    assert counts.tolist() == [0, 1, 0, 2]
    seg2 = np.array([[1, 1, 5], [1, -1, 0]], np.int32)
    counts = seen_pixels(counts, seg2)
    assert counts.tolist() == [0, 3, 0, 2, 0, 1]
    counts = seen_pixels(counts, np.full((2, 3), -2, np.int32))
    assert counts.tolist() == [0, 3, 0, 2, 0, 1]
