"""Verification φ and S (paper Eq. 6) against hand-computed numbers."""

from __future__ import annotations

import math

import pytest

from oval_ros.detections import Detection
from oval_ros.navigation.verification import (
    VerificationConfig,
    View,
    approach_evidence,
    candidate_column,
    combined_evidence,
    describe,
    detection_evidence,
    detection_weight,
    goal_terms,
    label_matches,
    verification_score,
    verify,
)

# 100 x 100 px views, area_ref_fraction 0.003 -> A_ref = 30 px².
CFG = VerificationConfig(min_phi=0.2)  # with the sighting gate (off by default)


def test_goal_terms_are_normalised_and_deduplicated() -> None:
    assert goal_terms("Cups", ["mug", "cup", "Coffee-Mug", ""]) == ["cup", "mug", "coffee mug"]


def test_label_matching_is_word_boundary_kmp() -> None:
    terms = goal_terms("cup", ["mug"])
    assert label_matches("red cups", terms)
    assert label_matches("Coffee MUG", terms)
    assert not label_matches("cupboard", terms)
    assert not label_matches("teacup", terms)


def test_weight_scales_with_box_area_up_to_reference() -> None:
    big = Detection("cup", 0.8, (0, 0, 10, 10))  # 100 px² >= 30 px²: w = score
    small = Detection("cup", 0.6, (0, 0, 3, 5))  # 15 px² = A_ref / 2
    assert detection_weight(big, 100, 100, CFG.area_ref_fraction) == pytest.approx(0.8)
    assert detection_weight(small, 100, 100, CFG.area_ref_fraction) == pytest.approx(0.3)


def test_phi_is_noisy_or_over_matching_boxes_of_all_views() -> None:
    views = [
        View((Detection("cup", 0.8, (0, 0, 10, 10)), Detection("cupboard", 0.9, (0, 0, 50, 50))),
             100, 100),
        View((), 100, 100),
        View((Detection("white mug", 0.5, (10, 10, 13, 15)),), 100, 100),  # w = 0.25
    ]
    phi = detection_evidence(views, goal_terms("cup", ["mug"]), CFG.area_ref_fraction)
    assert phi == pytest.approx(1.0 - (1.0 - 0.8) * (1.0 - 0.25))  # 0.85


def test_phi_is_zero_without_a_matching_box() -> None:
    views = [View((Detection("sofa", 0.9, (0, 0, 40, 40)),), 100, 100)] * 12
    assert detection_evidence(views, ["cup"], CFG.area_ref_fraction) == 0.0


def test_score_and_decision() -> None:
    assert verification_score(0.85, 0.3, 0.5) == pytest.approx(0.575)
    assert verification_score(1.0, 0.0, 0.25) == pytest.approx(0.25)
    seen = [View((Detection("cup", 0.9, (0, 0, 10, 10)),), 100, 100)]
    ok = verify(seen, "cup", [], 0.0, CFG)  # S = 0.5 * 0.9 = 0.45 >= 0.4
    assert ok.passed and ok.source == "detections" and ok.score == pytest.approx(0.45)
    assert ok.confidence == 0.0


def test_no_sighting_never_passes_unless_the_gate_is_off() -> None:
    nothing = [View((), 100, 100)] * 12
    sure = verify(nothing, "cup", [], 1.0, CFG)
    assert sure.score == pytest.approx(0.5) and not sure.passed  # S passes, φ = 0 < 0.2
    # φ just below and above the gate (one box of weight 0.19 / 0.21), C high enough for S.
    below = [View((Detection("cup", 0.19, (0, 0, 10, 10)),), 100, 100)]
    above = [View((Detection("cup", 0.21, (0, 0, 10, 10)),), 100, 100)]
    assert not verify(below, "cup", [], 0.9, CFG).passed
    assert verify(above, "cup", [], 0.9, CFG).passed
    # min_phi = 0 is the paper's rule: C alone passes from C = 0.8 up.
    paper = VerificationConfig(min_phi=0.0)
    assert not verify(nothing, "cup", [], 0.79, paper).passed
    assert verify(nothing, "cup", [], 0.8, paper).passed


def test_an_entry_in_none_of_the_views_is_said_so() -> None:
    nothing = [View((), 100, 100)] * 12
    unseen = verify(nothing, "cup", [], 0.5, CFG, seen=False)
    assert not unseen.passed and not unseen.seen
    assert describe(unseen).endswith("S 0.25; the entry was in none of the views")
    assert verify(nothing, "cup", [], 0.5, CFG).seen
    # A pass is a pass: the goal's boxes count whichever entry they were merged into.
    boxes = [View((Detection("cup", 0.9, (0, 0, 10, 10)),), 100, 100)]
    assert verify(boxes, "cup", [], 0.5, CFG, seen=False).passed


def test_description_names_the_decision_and_its_numbers() -> None:
    seen = [View((Detection("cup", 0.9, (0, 0, 10, 10)),), 100, 100)]
    assert describe(verify(seen, "cup", [], 0.1, CFG)) == (
        "verification passed: phi 0.90 (detections), C 0.10, S 0.50")
    cfg = VerificationConfig(use_vision_endpoint=True)
    assert describe(verify(seen, "cup", [], 0.1, cfg)).endswith(
        "S 0.50; vision endpoint requested but none given")


def test_endpoint_requested_without_one_falls_back_with_a_note() -> None:
    cfg = VerificationConfig(use_vision_endpoint=True)
    seen = [View((Detection("cup", 0.9, (0, 0, 10, 10)),), 100, 100)]
    result = verify(seen, "cup", [], 0.5, cfg, endpoint=None)
    assert result.source == "detections" and result.phi == pytest.approx(0.9)
    assert "none given" in result.note


def test_only_boxes_over_the_candidate_count_when_its_position_is_known() -> None:
    at = VerificationConfig(phi_at_candidate=True)
    cup = (2.0, 0.0)  # straight ahead of a base at the origin heading +x
    ahead = View((Detection("cup", 0.9, (40, 40, 60, 60)),), 100, 100, (0.0, 0.0, 0.0))
    assert candidate_column(ahead, cup, CFG.hfov, 0.0) == pytest.approx(49.5)
    left = (2.0, 2.0 * math.tan(math.radians(20.0)))  # 20° to the left: a smaller column
    column = candidate_column(ahead, left, CFG.hfov, 0.0)
    assert column is not None and column < 49.5 - 10
    assert candidate_column(ahead, (-2.0, 0.0), CFG.hfov, 0.0) is None  # behind
    assert candidate_column(View((), 100, 100), cup, CFG.hfov, 0.0) is None  # no pose
    # The same cup box, in a view turned away from the candidate: the cup seen there (the
    # next room) is not evidence for this candidate.
    away = View(ahead.detections, 100, 100, (0.0, 0.0, math.pi / 2))
    assert verify([ahead], "cup", [], 0.2, at, at=cup).phi == pytest.approx(0.9)
    assert verify([away], "cup", [], 0.2, at, at=cup).phi == 0.0
    assert not verify([away], "cup", [], 0.2, at, at=cup).passed
    # Off (the default), or without a position: every goal box counts (the paper's rule),
    # unless the entry was in none of the views: then boxes elsewhere are another object's.
    assert verify([away], "cup", [], 0.2, CFG, at=cup).phi == pytest.approx(0.9)
    assert verify([away], "cup", [], 0.2, CFG, at=cup, seen=False).phi == 0.0
    assert verify([ahead], "cup", [], 0.2, CFG, at=cup, seen=False).phi == pytest.approx(0.9)
    assert verify([away], "cup", [], 0.2, at).phi == pytest.approx(0.9)


def test_approach_frames_add_goal_boxes_over_the_candidate_within_range() -> None:
    # Up close a coffee table is under the camera's lower edge in most of the 12 views and
    # the labeller misses the rest; the frames on the way in saw it, over its position.
    table = (1.0, 0.0)
    turn = [View((Detection("sofa", 0.9, (0, 0, 50, 50)),), 100, 100, (0.3, 0.0, 0.0))]
    box = (Detection("coffee table", 0.8, (40, 60, 60, 80)),)
    near = View(box, 100, 100, (-1.0, 0.0, 0.0))  # 2 m behind it, facing it
    far = View(box, 100, 100, (-3.0, 0.0, 0.0))  # 4 m: beyond approach_range
    aside = View(box, 100, 100, (-1.0, 0.0, math.pi / 2))  # within range, facing away
    assert verify(turn, "coffee table", [], 0.9, CFG, at=table).phi == 0.0
    with_near = verify(turn, "coffee table", [], 0.9, CFG, at=table, approach=[near])
    assert with_near.phi == pytest.approx(0.8) and with_near.passed
    for other in (far, aside):
        assert verify(turn, "coffee table", [], 0.9, CFG, at=table, approach=[other]).phi == 0.0
    # Turn views and approach frames are independent evidence (noisy-or), and switched off
    # (approach_frames 0 leaves the agent's list empty) only the turn counts.
    both = verify([near], "coffee table", [], 0.9, CFG, at=table, approach=[near])
    assert both.phi == pytest.approx(1.0 - 0.2 * 0.2)
    assert combined_evidence(0.5, 0.5, 0.0) == pytest.approx(0.75)
    assert approach_evidence([View(box, 100, 100)], ["coffee table"], table, CFG) == 0.0
    # Without the candidate's position nothing can be said to be over it.
    assert verify(turn, "coffee table", [], 0.9, CFG, approach=[near]).phi == 0.0
