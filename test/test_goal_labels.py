"""Label validation, normalisation and the junk keyword filter (no ROS)."""

from __future__ import annotations

from pathlib import Path

import pytest

from oval_ros.goals.labels import (
    REASON_EMPTY,
    REASON_JUNK,
    REASON_NON_PRINTABLE,
    REASON_TOO_LONG,
    JunkFilter,
    LabelPreprocessor,
    normalise_label,
    singularise,
)


@pytest.mark.parametrize(
    ("raw", "expected"),
    [
        ("  Green   DESKS!! ", "green desk"),
        ("Coffee-Table", "coffee table"),
        ("boxes", "box"),
        ("benches", "bench"),
        ("batteries", "battery"),
        ("knives", "knife"),
        ("shelves", "shelf"),
        ("cookies", "cookie"),
        ("glasses", "glasses"),
        ("cactus", "cactus"),
        ("tvs", "tv"),
        ("bus", "bus"),
        ("various", "various"),
        ("stainless kettles", "stainless kettle"),
        ("TV_stand\t(2)", "tv stand 2"),
        ("people", "person"),
    ],
)
def test_normalise_label(raw: str, expected: str) -> None:
    assert normalise_label(raw) == expected


def test_singularise_leaves_singulars_alone() -> None:
    for word in ["cup", "glass", "sofa", "tennis", "famous", "as"]:
        assert singularise(word) == word


@pytest.fixture(scope="module")
def pre() -> LabelPreprocessor:
    return LabelPreprocessor()


@pytest.mark.parametrize(
    ("raw", "reason"),
    [
        ("", REASON_EMPTY),
        ("   ", REASON_EMPTY),
        ("!!! ...", REASON_EMPTY),
        ("x" * 65, REASON_TOO_LONG),
        ("cup\x00", REASON_NON_PRINTABLE),
        ("mug\nrack", REASON_NON_PRINTABLE),
    ],
)
def test_invalid_labels_are_refused(pre: LabelPreprocessor, raw: str, reason: str) -> None:
    check = pre.check(raw)
    assert check.label is None
    assert check.reason == reason


def test_length_limit_is_inclusive(pre: LabelPreprocessor) -> None:
    assert pre.check("a" * 64).label == "a" * 64


@pytest.mark.parametrize(
    ("raw", "rule"),
    [
        ("wall", "head wall"),
        ("White Walls", "head wall"),
        ("wooden floor", "head floor"),
        ("ceiling", "head ceiling"),
        ("Various objects", "head object"),
        ("various chairs", "word various"),
        ("living room", "head room"),
        ("indoor scene", "label indoor scene"),
        ("background", "word background"),
        ("a blurry background tree", "word background"),
        ("several chairs", "word several"),
    ],
)
def test_junk_labels(pre: LabelPreprocessor, raw: str, rule: str) -> None:
    check = pre.check(raw)
    assert check.label is None
    assert check.reason == REASON_JUNK
    assert rule in check.detail


@pytest.mark.parametrize(
    ("raw", "label"),
    [
        ("wall clock", "wall clock"),
        ("Floor Lamp", "floor lamp"),
        ("room divider", "room divider"),
        ("ceiling light", "ceiling light"),
        ("Chairs", "chair"),
    ],
)
def test_objects_named_after_structure_are_kept(
    pre: LabelPreprocessor, raw: str, label: str
) -> None:
    assert pre.check(raw).label == label


def test_junk_file_rules_are_normalised(tmp_path: Path) -> None:
    path = tmp_path / "junk.txt"
    path.write_text("# comment\n\nlabel Various Objects\nhead Walls\nword misc.\n")
    junk = JunkFilter.from_file(path)
    assert junk.labels == frozenset({"various object"})
    assert junk.heads == frozenset({"wall"})
    assert junk.words == frozenset({"misc"})
    assert junk.rule_for("misc box") == "word misc"
    assert junk.rule_for("box") is None


@pytest.mark.parametrize("line", ["wall", "colour red", "head two words", "word"])
def test_bad_junk_file_lines_raise(tmp_path: Path, line: str) -> None:
    path = tmp_path / "junk.txt"
    path.write_text(line + "\n")
    with pytest.raises(ValueError, match=r"junk\.txt:1"):
        JunkFilter.from_file(path)
