"""The navigation node's acceptance rule, without ROS: each refusal and its reason."""

from __future__ import annotations

import pytest

from oval_ros.goals.labels import LabelConfig, LabelPreprocessor
from oval_ros.navigation.acceptance import ACCEPTED, RunningGoal, acceptance, goal_check

LABELS = LabelPreprocessor(LabelConfig(max_length=40))


def known(phrase: str) -> bool:
    return phrase in {"cup", "toilet", "remote control"}


def accept(text: str, synonyms: tuple[str, ...] = (),
           running: RunningGoal | None = None) -> str:
    return acceptance(LABELS, text, synonyms, known, running)


def test_a_plain_goal_and_its_synonyms_are_accepted() -> None:
    assert accept("cup") == ACCEPTED == "accepted"
    assert accept("please find the remote control", ("remote", "clicker")) == ACCEPTED


@pytest.mark.parametrize(("text", "reason"), [
    ("", "refused goal: label_empty empty label"),
    ("   ", "refused goal: label_empty empty label"),
    ("x" * 41, "refused goal: label_too_long 41 > 40 characters"),
    ("bad\x07goal", "refused goal: label_non_printable non-printable character"),
    ("!!!", "refused goal: label_empty no letters or digits"),
    ("please find the", "refused goal: label_empty nothing to search for once articles and "
                        "requests are stripped"),
])
def test_each_refusal_says_why(text: str, reason: str) -> None:
    assert accept(text) == reason


def test_junk_is_refused_typed_or_once_parsed() -> None:
    assert accept("wall").startswith("refused goal: label_junk junk rule")
    assert accept("please find the wall").startswith("refused goal: label_junk")
    assert goal_check(LABELS, "please find the wall", known).label is None
    assert goal_check(LABELS, "please find the cup", known).label == "cup"


def test_every_synonym_must_pass_the_label_checks() -> None:
    refused = "refused: a synonym is empty, too long or not printable"
    for bad in ("", "y" * 41, "mug\x00"):
        assert accept("cup", ("mug", bad)) == refused, repr(bad)


def test_a_running_goal_is_named_before_any_other_refusal() -> None:
    running = RunningGoal("the white bathtub", "abc123")
    busy = ("busy with goal 'the white bathtub' (abc123); cancel it first "
            "(navigation/cancel or the action's cancel)")
    assert accept("toilet", running=running) == busy
    assert accept("", running=running) == busy
