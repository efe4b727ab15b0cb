"""The concept a memory label names and the concept-summed top label S_i (no ROS)."""

from __future__ import annotations

from pathlib import Path

import pytest

from oval_ros.goals.concepts import LabelConcepts, default_concepts
from oval_ros.goals.synonyms import LexiconLayer
from oval_ros.memory.entry import top_label


@pytest.mark.parametrize(("label", "concept"), [
    ("sofa", "sofa"),
    ("brown sectional couch", "sofa"),  # the longest head the lexicon holds
    ("silver remote control", "remote control"),
    ("tv remote", "remote control"),  # a remote, not a tv
    ("flat screen tv", "tv"),
    ("white cup", "cup"),
    ("cupboard", "cabinet"),  # whole words: not a cup
    ("low table", "low table"),  # no group holds its head: its own concept
])
def test_the_concept_of_a_label_is_its_head_terms_group(label: str, concept: str) -> None:
    assert default_concepts()(label) == concept


def test_a_custom_lexicon_defines_the_concepts(tmp_path: Path) -> None:
    path = tmp_path / "lexicon.yaml"
    path.write_text("low table: [coffee table]\n", encoding="utf-8")
    concepts = LabelConcepts(LexiconLayer(path))
    assert concepts("brown coffee table") == "low table"
    assert concepts("sofa") == "sofa"


def test_top_label_sums_a_concepts_evidence() -> None:
    labels = {"coffee table": 4.1, "sofa": 3.1, "brown sofa": 2.3, "sectional couch": 1.6}
    assert top_label(labels) == "coffee table"  # raw strings apart
    assert top_label(labels, default_concepts()) == "sofa"  # its heaviest wording
    assert top_label({}, default_concepts()) == ""
    # equal totals: the concept seen first, as for raw labels
    assert top_label({"cup": 1.0, "vase": 1.0}, default_concepts()) == "cup"
