"""S_m screening, the local-feature matcher and the merge rule (no ROS)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from oval_ros.memory.entry import EntryConfig, MemoryEntry, add_crops, make_crop, merge_entry
from oval_ros.memory.features import FeatureConfig, OpenCVMatcher
from oval_ros.memory.matching import (
    Decision,
    MatchConfig,
    centred_sigmoid,
    screen,
    similarity_score,
)

CFG = MatchConfig()
H1 = np.array([0.25, 0.25, 0.25, 0.25])
H_HALF = np.array([0.5, 0.5, 0.0, 0.0])  # Sim(H1, H_HALF) = 0.5
ORIGIN = np.zeros(3)


def test_centred_sigmoid() -> None:
    assert centred_sigmoid(0.0) == 0.0
    assert centred_sigmoid(2.0) == pytest.approx(2.0 / (1.0 + math.exp(-2.0)) - 1.0)


@pytest.mark.parametrize(
    ("h_j", "x_j", "expected"),
    [
        (H1, ORIGIN, 1.0),  # same scene, same place
        (H_HALF, ORIGIN, 0.75),  # (0.5·0.5 − 0 + 0.5) / 1
        (H1, np.array([0.1, 0.0, 0.0]), 1.0 - 0.5 * math.tanh(0.4)),  # 0.810026
        (H1, np.array([0.0, 3.0, 4.0]), 1.0 - 0.5 * math.tanh(20.0)),  # 5 m apart
    ],
)
def test_similarity_score_hand_computed(
    h_j: np.ndarray, x_j: np.ndarray, expected: float
) -> None:
    assert similarity_score(H1, h_j, ORIGIN, x_j, CFG) == pytest.approx(expected, abs=1e-9)


def test_both_thresholds_are_reachable_with_the_paper_constants() -> None:
    same = similarity_score(H1, H1, ORIGIN, np.array([0.05, 0.0, 0.0]), CFG)
    other_room = similarity_score(H1, np.array([0.1, 0.0, 0.0, 0.9]), ORIGIN,
                                  np.array([2.0, 0.0, 0.0]), CFG)
    band = similarity_score(H1, H1, ORIGIN, np.array([0.5, 0.0, 0.0]), CFG)
    assert screen(same, CFG) is Decision.SAME
    assert screen(other_room, CFG) is Decision.NEW
    assert screen(band, CFG) is Decision.AMBIGUOUS


def test_screen_boundaries_are_the_ambiguous_band() -> None:
    assert screen(0.8, CFG) is Decision.AMBIGUOUS
    assert screen(0.2, CFG) is Decision.AMBIGUOUS
    assert screen(0.8001, CFG) is Decision.SAME
    assert screen(0.1999, CFG) is Decision.NEW


def texture(seed: int, size: int = 256) -> np.ndarray:
    """A blurred random block pattern: a textured object surface."""
    rng = np.random.default_rng(seed)
    small = rng.integers(0, 256, (size // 8, size // 8, 3), dtype=np.uint8)
    img = cv2.resize(small, (size, size), interpolation=cv2.INTER_NEAREST)
    return cv2.GaussianBlur(img, (3, 3), 0)


def other_view(img: np.ndarray, angle: float, scale: float, shear: float) -> np.ndarray:
    """The same surface seen from another view: rotation, scale and shear."""
    h, w = img.shape[:2]
    m = cv2.getRotationMatrix2D((w / 2, h / 2), angle, scale)
    m[0, 1] += shear
    return cv2.warpAffine(img, m, (w, h), borderMode=cv2.BORDER_REFLECT)


def crop_of(img: np.ndarray) -> np.ndarray:
    return make_crop(img, (0, 0, img.shape[1], img.shape[0]), 128)


@pytest.mark.parametrize("method", ["sift", "orb"])
def test_matcher_same_object_other_view_matches_other_object_does_not(method: str) -> None:
    matcher = OpenCVMatcher(FeatureConfig(method=method))
    a = crop_of(texture(1))
    b = crop_of(other_view(texture(1), 20.0, 0.8, 0.1))
    c = crop_of(texture(2))
    same = matcher.count_matches([a], [b])
    different = matcher.count_matches([a], [c])
    assert same >= CFG.tau_m
    assert different < CFG.tau_m
    # The best pair of a buffer counts, so a buffer holding another object still matches.
    assert matcher.count_matches([c, a], [b]) == same


def test_matcher_without_keypoints_counts_zero() -> None:
    matcher = OpenCVMatcher()
    flat = np.full((64, 64, 3), 120, np.uint8)
    assert matcher.count_matches([flat], [crop_of(texture(1))]) == 0
    assert matcher.count_matches([], [crop_of(texture(1))]) == 0


def test_unknown_matcher_method() -> None:
    with pytest.raises(ValueError, match="akaze"):
        OpenCVMatcher(FeatureConfig(method="akaze"))


def test_make_crop_downscales_to_max_side() -> None:
    rgb = np.zeros((240, 320, 3), np.uint8)
    assert make_crop(rgb, (10, 20, 310, 170), 128).shape == (64, 128, 3)
    assert make_crop(rgb, (10, 20, 50, 40), 128).shape == (20, 40, 3)


def entry(conf: float, x: float, crops: int, tag: int) -> MemoryEntry:
    e = MemoryEntry(id=tag, label="cup", position=np.array([x, 0.0, 0.0]),
                    histogram=np.full(4, 0.25, np.float32) * tag, confidence=conf,
                    first_seen=float(tag), last_seen=float(tag))
    add_crops(e, [np.full((4, 4, 3), tag * 10 + k, np.uint8) for k in range(crops)], 5)
    return e


def test_add_crops_drops_the_oldest() -> None:
    e = entry(0.5, 0.0, 4, 1)
    add_crops(e, [np.full((4, 4, 3), 99, np.uint8)] * 3, 5)
    assert [int(c[0, 0, 0]) for c in e.crops] == [12, 13, 99, 99, 99]
    assert e.crops_total == 7


def test_merge_when_new_is_at_least_as_confident_overwrites() -> None:
    stored, new = entry(0.4, 1.0, 4, 1), entry(0.4, 2.0, 2, 2)
    stored.position_weight = new.position_weight = 1.0
    assert merge_entry(stored, new, EntryConfig(buffer_size=5))
    assert stored.position[0] == 1.5  # X: the evidence-weighted mean of the views (ours)
    assert stored.confidence == 0.4
    np.testing.assert_array_equal(stored.histogram, new.histogram)
    assert [int(c[0, 0, 0]) for c in stored.crops] == [11, 12, 13, 20, 21]
    assert (stored.observations, stored.last_seen, stored.id) == (2, 2.0, 1)


def test_merge_when_stored_is_more_confident_keeps_descriptors_and_buffer() -> None:
    stored, new = entry(0.9, 1.0, 2, 1), entry(0.3, 2.0, 2, 2)
    h_before = stored.histogram.copy()
    assert not merge_entry(stored, new, EntryConfig())
    assert (stored.position[0], stored.confidence) == (1.0, 0.9)
    np.testing.assert_array_equal(stored.histogram, h_before)
    assert [int(c[0, 0, 0]) for c in stored.crops] == [10, 11]
    assert (stored.observations, stored.last_seen) == (2, 2.0)


def test_merge_weaker_views_join_the_buffer_when_configured() -> None:
    stored, new = entry(0.9, 1.0, 2, 1), entry(0.3, 2.0, 1, 2)
    merge_entry(stored, new, EntryConfig(add_crops_when_weaker=True))
    assert stored.confidence == 0.9
    assert [int(c[0, 0, 0]) for c in stored.crops] == [10, 11, 20]
