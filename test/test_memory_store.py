"""MemoryStore on the paper's association path (S_m among same-label entries): insert / merge
branches, validation counters, removal, ids (no ROS). The default, label-free instance
association has its own tests in test_memory_association.py."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import cv2
import numpy as np
import pytest

from oval_ros.detections import Detection
from oval_ros.geometry import CameraIntrinsics, camera_pose_matrix
from oval_ros.memory.features import OpenCVMatcher
from oval_ros.memory.matching import AssociationConfig, AssociationMode
from oval_ros.memory.store import Fate, MemoryConfig, MemoryStore

K = CameraIntrinsics(320, 240, 200.0, 200.0, 160.0, 120.0)
CENTRE_BOX = (96, 56, 224, 184)  # 128 px square, centre pixel = image centre (159.5, 119.5)
WALL = (90, 120, 150)
PAPER = MemoryConfig(association=AssociationConfig(mode=AssociationMode.PAPER))


def texture(seed: int, size: int = 128) -> np.ndarray:
    rng = np.random.default_rng(seed)
    small = rng.integers(0, 256, (size // 8, size // 8, 3), dtype=np.uint8)
    return cv2.GaussianBlur(cv2.resize(small, (size, size), interpolation=cv2.INTER_NEAREST),
                            (3, 3), 0)


def warped(img: np.ndarray) -> np.ndarray:
    m = cv2.getRotationMatrix2D((img.shape[1] / 2, img.shape[0] / 2), 15.0, 0.85)
    return cv2.warpAffine(img, m, (img.shape[1], img.shape[0]), borderMode=cv2.BORDER_REFLECT)


def frame(
    patch: np.ndarray, box: tuple[int, int, int, int] = CENTRE_BOX,
    background: tuple[int, int, int] = WALL, depth: float = 2.0,
) -> tuple[np.ndarray, np.ndarray]:
    rgb = np.empty((240, 320, 3), np.uint8)
    rgb[:] = background
    rgb[box[1]: box[3], box[0]: box[2]] = patch
    return rgb, np.full((240, 320), depth, np.float32)


class CountingMatcher:
    """The OpenCV matcher, counting how often the ambiguous band asks it."""

    def __init__(self) -> None:
        self.inner = OpenCVMatcher()
        self.calls = 0

    def count_matches(self, crops_a: Sequence[np.ndarray], crops_b: Sequence[np.ndarray]) -> int:
        self.calls += 1
        return self.inner.count_matches(crops_a, crops_b)


def cam(x: float = 0.0, y: float = 0.0) -> np.ndarray:
    return camera_pose_matrix(x, y, 0.0, 1.0, 0.0)


@pytest.fixture
def store() -> MemoryStore:
    return MemoryStore(PAPER, matcher=CountingMatcher())


def calls(store: MemoryStore) -> int:
    assert isinstance(store.matcher, CountingMatcher)
    return store.matcher.calls


def test_first_observation_is_inserted_with_its_descriptors(store: MemoryStore) -> None:
    rgb, depth = frame(texture(1))
    [out] = store.insert_detections(rgb, depth, K, cam(), [Detection("Cups", 0.9, CENTRE_BOX)],
                                    stamp=3.0)
    assert (out.fate, out.entry_id, out.reason) == (Fate.INSERTED, 1, "new label")
    e = store.entries()[0]
    assert e.label == "cup" and e.raw_label == "Cups"
    # Camera 1 m high facing +x, a 128 px box at 2 m: the median of its depth points.
    np.testing.assert_allclose(e.position, [2.0, 0.0, 1.0], atol=0.01)
    assert 1.1 < e.extent < 1.3  # the 5-95 % span of a 1.28 m square
    assert e.labels == {"cup": pytest.approx(0.9)} and e.extent_views == 1
    assert e.confidence == 1.0
    assert e.histogram.shape == (8, 8, 4) and float(e.histogram.sum()) == pytest.approx(1.0)
    assert len(e.crops) == 1 and e.crops[0].shape == (128, 128, 3)
    assert (e.first_seen, e.last_seen, e.observations, e.scene_key) == (3.0, 3.0, 1, "default")


def test_same_place_same_scene_merges_above_tau_u(store: MemoryStore) -> None:
    rgb, depth = frame(texture(1))
    det = [Detection("cup", 0.9, CENTRE_BOX)]
    store.insert_detections(rgb, depth, K, cam(), det, 1.0)
    [out] = store.insert_detections(rgb, depth, K, cam(), det, 2.0)
    assert out.fate is Fate.MERGED and out.entry_id == 1
    assert out.reason == "S_m 1.000 > tau_u"
    assert calls(store) == 0
    [e] = store.entries()
    assert (e.observations, e.last_seen, len(e.crops)) == (2, 2.0, 2)


def test_other_room_far_away_is_new_below_tau_l(store: MemoryStore) -> None:
    rgb, depth = frame(texture(1))
    store.insert_detections(rgb, depth, K, cam(), [Detection("cup", 0.9, CENTRE_BOX)], 1.0)
    rgb2, depth2 = frame(texture(1), background=(240, 30, 200))
    [out] = store.insert_detections(rgb2, depth2, K, cam(y=3.0),
                                    [Detection("cup", 0.9, CENTRE_BOX)], 2.0)
    assert out.fate is Fate.INSERTED and out.entry_id == 2
    assert out.reason.endswith("< tau_l")
    assert calls(store) == 0


def test_other_label_is_never_matched(store: MemoryStore) -> None:
    rgb, depth = frame(texture(1))
    store.insert_detections(rgb, depth, K, cam(), [Detection("cup", 0.9, CENTRE_BOX)], 1.0)
    [out] = store.insert_detections(rgb, depth, K, cam(), [Detection("mug", 0.9, CENTRE_BOX)],
                                    2.0)
    assert (out.fate, out.reason) == (Fate.INSERTED, "new label")


def test_ambiguous_band_same_object_from_another_view_merges(store: MemoryStore) -> None:
    rgb, depth = frame(texture(1))
    store.insert_detections(rgb, depth, K, cam(), [Detection("cup", 0.9, CENTRE_BOX)], 1.0)
    rgb2, depth2 = frame(warped(texture(1)))
    # The camera moved 0.5 m sideways: X differs by 0.5 m, S_m ≈ 0.5 (ambiguous).
    [out] = store.insert_detections(rgb2, depth2, K, cam(y=0.5),
                                    [Detection("cup", 0.9, CENTRE_BOX)], 2.0)
    assert calls(store) == 1
    assert out.fate is Fate.MERGED and out.entry_id == 1
    assert "ambiguous" in out.reason
    assert len(store.entries()) == 1


def test_ambiguous_band_other_object_is_new(store: MemoryStore) -> None:
    rgb, depth = frame(texture(1))
    store.insert_detections(rgb, depth, K, cam(), [Detection("cup", 0.9, CENTRE_BOX)], 1.0)
    rgb2, depth2 = frame(texture(2))
    [out] = store.insert_detections(rgb2, depth2, K, cam(y=0.5),
                                    [Detection("cup", 0.9, CENTRE_BOX)], 2.0)
    assert calls(store) == 1
    assert out.fate is Fate.INSERTED and out.entry_id == 2
    assert "ambiguous" in out.reason


def test_ambiguous_band_without_feature_matching_is_new() -> None:
    store = MemoryStore(dataclasses.replace(PAPER, use_feature_matching=False),
                        matcher=CountingMatcher())
    rgb, depth = frame(texture(1))
    store.insert_detections(rgb, depth, K, cam(), [Detection("cup", 0.9, CENTRE_BOX)], 1.0)
    [out] = store.insert_detections(rgb, depth, K, cam(y=0.5),
                                    [Detection("cup", 0.9, CENTRE_BOX)], 2.0)
    assert out.fate is Fate.INSERTED and out.reason.endswith("matching off")
    assert calls(store) == 0


def test_merge_rule_through_the_store(store: MemoryStore) -> None:
    # Box 20 px right of centre with the camera 0.2 m to the left (map +y): same X.
    off_box = (116, 56, 244, 184)
    rgb_off, depth = frame(texture(1), box=off_box)
    rgb_mid, _ = frame(texture(1))
    det_off, det_mid = Detection("cup", 0.9, off_box), Detection("cup", 0.9, CENTRE_BOX)
    store.insert_detections(rgb_off, depth, K, cam(y=0.2), [det_off], 1.0)
    [e] = store.entries()
    c_off = e.confidence
    # sigma = 10 holds at 640 px wide; the store scales it to this image width.
    assert c_off == pytest.approx(np.exp(-10.0 * K.width / 640 * 20.0 * 2.0 / 128**2))
    [out] = store.insert_detections(rgb_mid, depth, K, cam(), [det_mid], 2.0)
    assert out.fate is Fate.MERGED
    assert (e.confidence, len(e.crops)) == (1.0, 2)  # C_i ≤ C_j: overwritten, crops added
    [out] = store.insert_detections(rgb_off, depth, K, cam(y=0.2), [det_off], 3.0)
    assert out.fate is Fate.MERGED
    assert (e.confidence, len(e.crops), e.observations) == (1.0, 2, 3)  # C_i > C_j: kept


def test_two_boxes_of_one_frame_are_two_instances(store: MemoryStore) -> None:
    rgb, depth = frame(texture(1))
    dets = [Detection("cup", 0.9, CENTRE_BOX), Detection("cup", 0.8, CENTRE_BOX)]
    outs = store.insert_detections(rgb, depth, K, cam(), dets, 1.0)
    assert [(o.fate, o.entry_id) for o in outs] == [(Fate.INSERTED, 1), (Fate.INSERTED, 2)]
    assert outs[1].reason == "only same-frame entries"


def test_validation_drops_and_counts(store: MemoryStore) -> None:
    rgb, depth = frame(texture(1))
    depth[:, :40] = np.nan
    good = (100, 60, 140, 100)
    dets = [
        Detection("cup", float("nan"), good), Detection("cup", float("inf"), good),
        Detection("cup", 1.5, good), Detection("", 0.9, good), Detection("x" * 80, 0.9, good),
        Detection("wall", 0.9, good), Detection("various objects", 0.9, good),
        Detection("cup", 0.9, (10, 10, 10, 50)), Detection("cup", 0.9, (50, 10, 20, 50)),
        Detection("cup", 0.9, (400, 10, 500, 50)), Detection("cup", 0.9, (-20, -20, 0, 5)),
        Detection("plant", 0.9, (0, 100, 30, 140)),
        Detection("sofa", 0.9, (-40, 100, 60, 140)),  # clipped to (0, 100, 60, 140)
    ]
    outs = store.insert_detections(rgb, depth, K, cam(), dets, 1.0)
    assert [o.reason for o in outs[:12]] == [
        "score_not_finite", "score_not_finite", "score_out_of_range", "label_empty",
        "label_too_long", "label_junk", "label_junk", "box_zero_area", "box_zero_area",
        "box_outside", "box_outside", "no_depth",
    ]
    assert all(o.fate is Fate.DROPPED and o.entry_id is None for o in outs[:12])
    assert dict(store.dropped) == {
        "score_not_finite": 2, "score_out_of_range": 1, "label_empty": 1,
        "label_too_long": 1, "label_junk": 2, "box_zero_area": 2, "box_outside": 2,
        "no_depth": 1,
    }
    assert outs[12].fate is Fate.INSERTED
    [sofa] = store.entries()
    # Clipped box centre u = 29.5 lands in the NaN columns: X is the median of the valid
    # depth points (columns 40-59, median u ~ 49.5) at 2 m.
    np.testing.assert_allclose(sofa.position[:2], [2.0, -(49.5 - 160.0) * 2.0 / 200.0],
                               atol=0.02)
    assert sofa.crops[0].shape == (40, 60, 3)


def test_frame_size_mismatch_raises(store: MemoryStore) -> None:
    rgb, depth = frame(texture(1))
    with pytest.raises(ValueError, match="sizes differ"):
        store.insert_detections(rgb[:100], depth, K, cam(), [], 0.0)


def test_remove_by_id(store: MemoryStore) -> None:
    rgb, depth = frame(texture(1))
    store.insert_detections(rgb, depth, K, cam(), [Detection("cup", 0.9, CENTRE_BOX),
                                                   Detection("desk", 0.9, CENTRE_BOX)], 1.0)
    assert store.remove(1)
    assert not store.remove(1)
    assert [e.id for e in store.entries()] == [2]
    assert store.query("cup").entries == []
    assert [e.id for e in store.query("desk").entries] == [2]


def test_ids_are_deterministic() -> None:
    def run() -> list[tuple[str, int | None]]:
        s = MemoryStore(PAPER)
        out = []
        for k in range(4):
            rgb, depth = frame(texture(k % 2))
            dets = [Detection("cup", 0.9, CENTRE_BOX), Detection("wall", 0.9, CENTRE_BOX)]
            out += [(o.fate.value, o.entry_id)
                    for o in s.insert_detections(rgb, depth, K, cam(y=k), dets, float(k))]
        return out

    first = run()
    assert first == run()
    # Cameras 1 m apart, textures 0, 1, 0, 1: the band's feature matching re-finds 1 and 2.
    assert [(a, i) for a, i in first if a != "dropped"] == [
        ("inserted", 1), ("inserted", 2), ("merged", 1), ("merged", 2)]


def test_clear_scene_without_database(store: MemoryStore) -> None:
    rgb, depth = frame(texture(1))
    store.insert_detections(rgb, depth, K, cam(), [Detection("cup", 0.9, CENTRE_BOX)], 1.0)
    assert store.clear_scene("elsewhere") == 0 and len(store.entries()) == 1
    assert store.clear_scene() == 1 and store.entries() == []
    with pytest.raises(RuntimeError):
        store.save_scene()


def test_change_journal_lists_what_changed_since_it_was_taken(store: MemoryStore) -> None:
    first = store.take_changes()
    assert first.reset and first.changed == () and first.removed == ()
    rgb, depth = frame(texture(1))
    store.insert_detections(rgb, depth, K, cam(), [Detection("cup", 0.9, CENTRE_BOX),
                                                   Detection("desk", 0.9, CENTRE_BOX)], 1.0)
    inserted = store.take_changes()
    assert not inserted.reset and [e.id for e in inserted.changed] == [1, 2]
    assert store.take_changes() == type(inserted)(False, (), ())  # nothing since
    store.insert_detections(rgb, depth, K, cam(), [Detection("cup", 0.9, CENTRE_BOX)], 2.0)
    assert store.reject(2, "desk") == ["desk"]
    store.remove(1)
    changes = store.take_changes()
    assert [e.id for e in changes.changed] == [2] and changes.removed == (1,)
    store.clear_scene()
    cleared = store.take_changes()
    assert cleared.reset and cleared.changed == ()
