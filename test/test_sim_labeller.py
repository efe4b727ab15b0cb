"""Simulated auto-labeller: observed error rates match the configured noise model."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from oval_ros.detections import Detection
from sim_bridge.catalog import CATEGORIES as SIM_CATEGORIES
from sim_bridge.labeller import (
    AutoLabeller,
    InstanceInfo,
    LabellerConfig,
    Vocabulary,
    evaluation_category_of,
    instance_infos,
    load_vocabulary,
)
from sim_bridge.world import SEG_FLOOR, SEG_NONE, SEG_WALL
from sim_bridge.world_generator import small_world

H, W = 120, 160  # small frames keep the many-frame rate tests fast
QUIET = LabellerConfig(
    miss_base=0.0,
    miss_per_metre=0.0,
    miss_small=0.0,
    miss_margin=0.0,
    wrong_label_rate=0.0,
    junk_rate=0.0,
    scene_junk_rate=0.0,
    adjective_rate=0.0,
    score_noise_std=0.0,
)
CATEGORIES = ["sofa", "tv", "cabinet", "cup", "armchair", "monitor"]


@pytest.fixture(scope="module")
def vocab() -> Vocabulary:
    return load_vocabulary()


def grid_frame(
    side: int, depth_m: float, rows: int = 3, cols: int = 4
) -> tuple[np.ndarray, np.ndarray, dict[int, InstanceInfo]]:
    """Instances of side x side px on a grid well inside the image (no margin effects)."""
    seg = np.full((H, W), SEG_NONE, np.int32)
    depth = np.full((H, W), np.inf, np.float32)
    infos: dict[int, InstanceInfo] = {}
    for r in range(rows):
        for c in range(cols):
            iid = 1 + r * cols + c
            v0, u0 = 12 + r * 36, 12 + c * 38
            seg[v0 : v0 + side, u0 : u0 + side] = iid
            depth[v0 : v0 + side, u0 : u0 + side] = depth_m
            infos[iid] = InstanceInfo(CATEGORIES[iid % len(CATEGORIES)], "red")
    return seg, depth, infos


def observed_miss_rate(labeller: AutoLabeller, frame: tuple, frames: int) -> float:
    seg, depth, infos = frame
    found = sum(len(labeller.label(seg, depth, infos)) for _ in range(frames))
    return 1.0 - found / (frames * len(infos))


def test_vocabulary_shape(vocab: Vocabulary) -> None:
    assert len(vocab.categories) == 33
    assert set(vocab.categories) == set(SIM_CATEGORIES)
    for cat, words in vocab.wordings.items():
        assert len(words) >= 3 and any(" " in w for w in words), cat
        assert words[0] == cat
    assert {"couch", "television", "flat screen tv"} <= set(
        vocab.wordings["sofa"] + vocab.wordings["tv"]
    )
    assert vocab.confusions["cabinet"][0] == "wardrobe"
    assert "tv" in vocab.confusions["monitor"] and "vase" in vocab.confusions["cup"]
    # Realistic cross-category wordings exist on word boundaries ("desk lamp" has "desk"),
    # and "cupboard" does not contain the category word "cup" on a word boundary.
    assert re.search(r"\bdesk\b", "desk lamp") and "desk lamp" in vocab.wordings["lamp"]
    assert "cupboard" in vocab.wordings["cabinet"] and not re.search(r"\bcup\b", "cupboard")
    assert set(vocab.junk["scene"]) == {"various objects", "room", "indoor scene"}


def test_instance_infos_from_world() -> None:
    infos = instance_infos(small_world().objects)
    assert infos[4] == InstanceInfo("sofa", "blue") and len(infos) == 7


def test_evaluation_category_of(vocab: Vocabulary) -> None:
    assert evaluation_category_of("grey sofa", vocab) == "sofa"
    assert evaluation_category_of("Light Blue microwave oven", vocab) == "microwave"
    assert evaluation_category_of("sofa chair", vocab) == "armchair"
    assert evaluation_category_of("wall", vocab) is None
    assert evaluation_category_of("spaceship", vocab) is None


def test_miss_rate_grows_with_distance(vocab: Vocabulary) -> None:
    cfg = dataclasses.replace(QUIET, miss_base=0.05, miss_per_metre=0.1)
    labeller = AutoLabeller(vocab, cfg, seed=1)
    near = observed_miss_rate(labeller, grid_frame(24, 1.5), 300)
    far = observed_miss_rate(labeller, grid_frame(24, 4.0), 400)
    # 4 m: 1 - (1 - 0.05) * (1 - 0.1 * (4 - 2)) = 0.24; 1.5 m: only the base rate.
    assert near == pytest.approx(0.05, abs=0.02)
    assert far == pytest.approx(0.24, abs=0.025)
    half = AutoLabeller(vocab, dataclasses.replace(cfg, noise_scale=0.5), seed=1)
    # noise_scale 0.5 halves every term: 1 - (1 - 0.025) * (1 - 0.1) = 0.1225.
    assert observed_miss_rate(half, grid_frame(24, 4.0), 400) == pytest.approx(0.1225, abs=0.02)
    beyond = observed_miss_rate(half, grid_frame(24, np.inf), 50)  # beyond the depth range
    assert beyond == pytest.approx(1 - 0.975 * 0.5, abs=0.06)


def test_miss_rate_small_area(vocab: Vocabulary) -> None:
    cfg = dataclasses.replace(QUIET, miss_small=0.5, min_pixels=10)
    labeller = AutoLabeller(vocab, cfg, seed=2)
    area = 6 * 6 / (H * W)
    expected = 0.5 * (1.0 - area / cfg.small_area_fraction)
    assert observed_miss_rate(labeller, grid_frame(6, 1.0), 400) == pytest.approx(
        expected, abs=0.03
    )
    assert observed_miss_rate(labeller, grid_frame(24, 1.0), 50) == 0.0


def test_miss_rate_at_margin(vocab: Vocabulary) -> None:
    cfg = dataclasses.replace(QUIET, miss_margin=0.3)
    labeller = AutoLabeller(vocab, cfg, seed=3)
    margin = cfg.margin_fraction * min(H, W)  # 6 px
    for gap, expected in ((0, 0.3), (3, 0.3 * (1 - 3 / margin)), (10, 0.0)):
        seg = np.full((H, W), SEG_NONE, np.int32)
        depth = np.full((H, W), 2.0, np.float32)
        infos = {}
        for k in range(8):  # 20 px boxes at the left and right borders
            u0 = gap if k % 2 == 0 else W - gap - 20
            v0 = 10 + 25 * (k // 2)
            seg[v0 : v0 + 20, u0 : u0 + 20] = k + 1
            infos[k + 1] = InstanceInfo("chair", "black")
        rate = observed_miss_rate(labeller, (seg, depth, infos), 300)
        assert rate == pytest.approx(expected, abs=0.03), gap


def test_wrong_label_rate_and_score(vocab: Vocabulary) -> None:
    cfg = dataclasses.replace(QUIET, wrong_label_rate=0.2, adjective_rate=0.5)
    labeller = AutoLabeller(vocab, cfg, seed=4)
    seg, depth, infos = grid_frame(24, 2.0)
    wrong = total = 0
    right_scores: dict[tuple, float] = {}
    wrong_scores: dict[tuple, float] = {}
    for _ in range(400):
        for det in labeller.label(seg, depth, infos):
            iid = int(seg[det.box[1], det.box[0]])
            cat = evaluation_category_of(det.label, vocab)
            assert cat is not None
            total += 1
            if cat != infos[iid].category:
                assert cat in vocab.confusions[infos[iid].category]
                wrong += 1
                wrong_scores[det.box] = det.score
            else:
                right_scores[det.box] = det.score
    assert wrong / total == pytest.approx(0.2, abs=0.02)
    for box, s in wrong_scores.items():
        assert s == pytest.approx(right_scores[box] * cfg.wrong_label_score_factor)


def test_adjective_rate(vocab: Vocabulary) -> None:
    cfg = dataclasses.replace(QUIET, adjective_rate=0.3)
    labeller = AutoLabeller(vocab, cfg, seed=5)
    seg, depth, infos = grid_frame(24, 2.0)
    labels = [d.label for _ in range(400) for d in labeller.label(seg, depth, infos)]
    with_adj = sum(lbl.startswith("red ") for lbl in labels)
    assert with_adj / len(labels) == pytest.approx(0.3, abs=0.02)


def junk_frame() -> tuple[np.ndarray, np.ndarray]:
    seg = np.full((H, W), SEG_WALL, np.int32)
    seg[:15] = SEG_FLOOR  # ceiling (upper half)
    seg[90:] = SEG_FLOOR  # floor (lower half)
    seg[50:70, 50:80] = 1
    return seg, np.full((H, W), 2.0, np.float32)


def test_junk_rate(vocab: Vocabulary) -> None:
    cfg = dataclasses.replace(QUIET, junk_rate=0.4, scene_junk_rate=0.1)
    labeller = AutoLabeller(vocab, cfg, seed=6)
    seg, depth = junk_frame()
    counts = {"wall": 0, "floor": 0, "ceiling": 0, "scene": 0}
    frames = 1500
    for _ in range(frames):
        for det in labeller.label(seg, depth, {1: InstanceInfo("bed", "white")}):
            if det.label in counts:
                counts[det.label] += 1
                expected_box = {"wall": (0, 15, W, 90), "floor": (0, 90, W, H)}
                assert det.box == expected_box.get(det.label, (0, 0, W, 15))
            elif det.label in vocab.junk["scene"]:
                counts["scene"] += 1
                assert det.box == (0, 0, W, H)
            assert 0.0 <= det.score <= 1.0
    for kind in ("wall", "floor", "ceiling"):
        assert counts[kind] / frames == pytest.approx(0.4, abs=0.05), kind
    assert counts["scene"] / frames == pytest.approx(0.1, abs=0.025)


def random_scene(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, dict]:
    """Walls, floor and overlapping disc-shaped instances at random depths and places."""
    seg = np.full((H, W), SEG_WALL, np.int32)
    seg[85:] = SEG_FLOOR
    depth = rng.uniform(0.5, 8.0, size=(H, W)).astype(np.float32)
    vv, uu = np.mgrid[0:H, 0:W]
    infos = {}
    for iid in range(1, 16):
        cu, cv, r = rng.uniform(0, W), rng.uniform(0, H), rng.uniform(2, 20)
        seg[(uu - cu) ** 2 + (vv - cv) ** 2 < r * r] = iid
        infos[iid] = InstanceInfo(str(rng.choice(CATEGORIES)), "green")
    return seg, depth, infos


def test_noise_scale_zero_is_perfect(vocab: Vocabulary) -> None:
    labeller = AutoLabeller(vocab, LabellerConfig(noise_scale=0.0), seed=7)
    rng = np.random.default_rng(0)
    for _ in range(20):
        seg, depth, infos = random_scene(rng)
        visible = {i for i in infos if np.count_nonzero(seg == i) >= labeller.config.min_pixels}
        dets = labeller.label(seg, depth, infos)
        assert len(dets) == len(visible)
        by_box = {}
        for i in visible:
            rows, cols = np.nonzero(seg == i)
            by_box[(cols.min(), rows.min(), cols.max() + 1, rows.max() + 1)] = i
        for det in dets:
            iid = by_box[det.box]
            assert evaluation_category_of(det.label, vocab) == infos[iid].category
            assert det.label.removeprefix("green ") in vocab.wordings[infos[iid].category]


def test_boxes_match_masks_and_scores_in_range(vocab: Vocabulary) -> None:
    cfg = dataclasses.replace(QUIET, canonical_rate=0.0)
    labeller = AutoLabeller(vocab, cfg, seed=8)
    seg, depth, infos = random_scene(np.random.default_rng(1))
    dets = labeller.label(seg, depth, infos)
    assert dets
    for det in dets:
        x0, y0, x1, y1 = det.box
        assert 0 <= x0 < x1 <= W and 0 <= y0 < y1 <= H
        ids = set(np.unique(seg[y0:y1, x0:x1]).tolist()) - {SEG_WALL, SEG_FLOOR}
        matches = []
        for i in ids:
            rows, cols = np.nonzero(seg == i)
            if (cols.min(), rows.min(), cols.max() + 1, rows.max() + 1) == det.box:
                matches.append(i)
        assert len(matches) == 1
        assert 0.0 <= det.score <= 1.0
        # Non-canonical wordings only: the category name itself never passes through.
        assert det.label != infos[matches[0]].category
    assert [f.name for f in dataclasses.fields(Detection)] == ["label", "score", "box"]
    assert all(type(d) is Detection for d in dets)


def test_score_prefers_big_near_central(vocab: Vocabulary) -> None:
    labeller = AutoLabeller(vocab, QUIET, seed=9)
    big = labeller.base_score(1.0, (50, 30, 110, 90), W, H)
    far = labeller.base_score(6.0, (50, 30, 110, 90), W, H)
    small = labeller.base_score(1.0, (77, 57, 83, 63), W, H)
    corner = labeller.base_score(1.0, (0, 0, 60, 60), W, H)
    assert big > far and big > small and big > corner
    assert QUIET.score_min <= min(far, small, corner) and big <= QUIET.score_max


def test_determinism_with_seed(vocab: Vocabulary) -> None:
    def run(seed: int) -> list[list[Detection]]:
        labeller = AutoLabeller(vocab, LabellerConfig(), seed=seed)
        rng = np.random.default_rng(3)
        return [labeller.label(*random_scene(rng)) for _ in range(10)]

    assert run(11) == run(11)
    assert run(11) != run(12)


def test_frame_key_makes_a_frame_independent_of_history(vocab: Vocabulary) -> None:
    frames = [random_scene(np.random.default_rng(k)) for k in range(4)]
    a = AutoLabeller(vocab, LabellerConfig(), seed=5)
    b = AutoLabeller(vocab, LabellerConfig(), seed=5)
    # b skips frames 0-2 (as a dropped message would); frame 3 still gets the same labels.
    in_order = [a.label(*f, frame_key=k) for k, f in enumerate(frames)]
    assert b.label(*frames[3], frame_key=3) == in_order[3]
    assert a.label(*frames[3], frame_key=4) != in_order[3]
