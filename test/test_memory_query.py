"""KMP, word-boundary search and the ranked memory query (no ROS)."""

from __future__ import annotations

import math
from functools import partial

import numpy as np
import pytest

from oval_ros.goals.labels import LabelPreprocessor
from oval_ros.goals.synonyms import SynonymProvider
from oval_ros.memory.entry import MemoryEntry, top_label
from oval_ros.memory.kmp import kmp_contains, kmp_find_all, names_head, prefix_function
from oval_ros.memory.query import LabelIndex, QueryConfig, query, rank_entries


def test_prefix_function_hand_computed() -> None:
    assert prefix_function("abacaba") == [0, 0, 1, 0, 1, 2, 3]
    assert prefix_function("aabaaab") == [0, 1, 0, 1, 2, 2, 3]
    assert prefix_function("aaaa") == [0, 1, 2, 3]
    assert prefix_function("") == []


def test_kmp_agrees_with_python_on_random_strings() -> None:
    rng = np.random.default_rng(7)
    for trial in range(3000):
        alphabet = "ab" if trial % 2 else "abc "
        text = "".join(rng.choice(list(alphabet), size=int(rng.integers(0, 30))))
        pattern = "".join(rng.choice(list(alphabet), size=int(rng.integers(1, 5))))
        expected = [i for i in range(len(text)) if text.startswith(pattern, i)]
        assert list(kmp_find_all(text, pattern)) == expected, (text, pattern)
        assert kmp_contains(text, pattern) == (pattern in text)


def test_kmp_refuses_empty_pattern() -> None:
    with pytest.raises(ValueError):
        list(kmp_find_all("abc", ""))
    assert kmp_contains("abc", "")


@pytest.mark.parametrize(
    ("text", "pattern", "expected"),
    [
        ("green desk", "desk", True),
        ("desk lamp", "desk", False),  # a lamp
        ("tv remote", "tv", False),  # a remote
        ("tv remote", "remote", True),
        ("cupboard", "cup", False),
        ("tvstand", "tv", False),
        ("flat screen tv", "tv", True),
        ("small coffee table", "coffee table", True),
        ("coffee table", "table", True),
        ("coffee table", "ee t", False),
        ("teacup cup", "cup", True),  # the second occurrence is on boundaries
        ("cup teacup", "cup", False),
        ("desk", "green desk", False),
    ],
)
def test_names_head(text: str, pattern: str, expected: bool) -> None:
    assert names_head(text, pattern) is expected


def make(entry_id: int, label: str, conf: float = 0.5, x: float = 0.0,
         labels: dict[str, float] | None = None) -> MemoryEntry:
    labels = labels or {label: 1.0}
    return MemoryEntry(id=entry_id, label=top_label(labels), position=np.array([x, 0.0, 0.0]),
                       histogram=np.zeros(4, np.float32), confidence=conf, labels=labels)


@pytest.fixture(scope="module")
def pre() -> LabelPreprocessor:
    return LabelPreprocessor()


@pytest.fixture
def memory() -> tuple[LabelIndex, dict[int, MemoryEntry]]:
    labels = ["green desk", "cupboard", "tvstand", "flat screen tv", "couch", "coffee mug",
              "cup", "desk", "tv stand"]
    entries = {i: make(i, lab, conf=0.1 * i) for i, lab in enumerate(labels, start=1)}
    index = LabelIndex()
    for e in entries.values():
        index.add_entry(e)
    return index, entries


def labels_of(result_entries: list[MemoryEntry]) -> list[str]:
    return [e.label for e in result_entries]


def test_query_on_word_boundaries(
    memory: tuple[LabelIndex, dict[int, MemoryEntry]], pre: LabelPreprocessor
) -> None:
    index, entries = memory
    assert labels_of(query("desk", [], index, entries, pre).entries) == ["desk", "green desk"]
    assert labels_of(query("Cups", [], index, entries, pre).entries) == ["cup"]
    assert labels_of(query("TV", [], index, entries, pre).entries) == ["flat screen tv"]


def test_query_with_lexicon_synonyms(
    memory: tuple[LabelIndex, dict[int, MemoryEntry]], pre: LabelPreprocessor
) -> None:
    index, entries = memory
    provider = SynonymProvider()
    sofa = provider.expand("sofa")
    result = query("sofa", sofa.synonyms, index, entries, pre)
    assert labels_of(result.entries) == ["couch"]
    cup = provider.expand("cup")
    result = query("cup", cup.synonyms, index, entries, pre)
    assert labels_of(result.entries) == ["cup", "coffee mug"]  # not "cupboard"
    assert result.terms[0] == "cup" and "mug" in result.terms


def test_query_refuses_junk_and_invalid_terms(
    memory: tuple[LabelIndex, dict[int, MemoryEntry]], pre: LabelPreprocessor
) -> None:
    index, entries = memory
    result = query("wall", ["", "desk"], index, entries, pre)
    assert result.terms == ("desk",)
    assert set(result.rejected) == {"wall", ""}
    assert result.rejected["wall"].startswith("label_junk")
    assert labels_of(result.entries) == ["desk", "green desk"]


def test_rank_by_confidence_then_distance() -> None:
    a, b, c = make(1, "cup", 0.5, 4.0), make(2, "cup", 0.5, 1.0), make(3, "cup", 0.9, 9.0)
    assert [e.id for e in rank_entries([a, b, c], position=(0.0, 0.0))] == [3, 2, 1]
    assert [e.id for e in rank_entries([a, b, c], position=(5.0, 0.0, 0.0))] == [3, 1, 2]
    assert [e.id for e in rank_entries([b, a, c])] == [3, 1, 2]  # ties by id


def test_rank_is_the_documented_order_on_random_ties() -> None:
    """The grouped sorts give exactly one sort by the documented key: (share step
    descending, preferred first, C descending, distance, id), with many ties in each."""
    rng = np.random.default_rng(3)
    for _ in range(300):
        n = int(rng.integers(1, 40))
        entries = [MemoryEntry(i, "cup", np.array([float(rng.choice([0.0, 1.0, 2.5])),
                                                   float(rng.choice([0.0, 1.0])), 0.0]),
                               np.zeros((2, 2, 2), np.float32),
                               float(rng.choice([0.5, 0.9, rng.uniform()])))
                   for i in rng.permutation(np.arange(1, n + 1)).tolist()]
        shares = {e.id: float(rng.choice([1.0, 0.95, 0.7, 0.45, 0.3]))
                  for e in entries if rng.uniform() < 0.8}
        preferred = frozenset(e.id for e in entries if rng.uniform() < 0.3)
        position = (0.0, 0.0) if rng.uniform() < 0.5 else None

        expected = sorted(entries, key=partial(documented_key, shares=shares,
                                               preferred=preferred, position=position))
        assert rank_entries(entries, shares, position, preferred=preferred) == expected


def documented_key(e: MemoryEntry, shares: dict[int, float], preferred: frozenset[int],
                   position: tuple[float, float] | None) -> tuple[float, bool, float, float, int]:
    level = math.floor(shares.get(e.id, 1.0) / QueryConfig().share_step + 1e-9) \
        * QueryConfig().share_step
    far = 0.0 if position is None else math.dist(position, e.position[:2].tolist())
    return (-level, e.id not in preferred, -e.confidence, far, e.id)


def test_index_remove_forgets_labels() -> None:
    index = LabelIndex()
    index.add(1, "green desk")
    index.add(2, "green desk")
    assert index.matching_ids("desk") == {1, 2}
    index.remove(1, "green desk")
    assert index.matching_ids("desk") == {2}
    index.remove(2, "green desk")
    assert index.matching_ids("desk") == set()
    assert index.ids_by_label == {} and index.labels_by_word == {}
    # A word twice in one label (the fuzz found it: a KeyError left the store half-merged).
    index.add(3, "cup cup")
    assert index.matching_ids("cup") == {3}
    index.remove(3, "cup cup")
    assert index.ids_by_label == {} and index.labels_by_word == {}


def test_labels_are_evidence_the_share_decides() -> None:
    """Called "potted plant" once and "vase" twenty times: a vase candidate, not a plant."""
    pre = LabelPreprocessor()
    vase = make(1, "vase", 0.9, labels={"potted plant": 0.5, "vase": 10.0})
    plant = make(2, "potted plant", 0.2, labels={"potted plant": 3.0, "flower vase": 1.0})
    entries = {1: vase, 2: plant}
    index = LabelIndex()
    for e in entries.values():
        index.add_entry(e)
    assert vase.label == "vase"
    result = query("potted plant", ["plant"], index, entries, pre)
    assert labels_of(result.entries) == ["potted plant"]
    assert result.shares == {2: pytest.approx(0.75)}
    result = query("vase", [], index, entries, pre)
    assert labels_of(result.entries) == ["vase"]  # 1/4 of the plant's evidence < min_share
    low = query("vase", [], index, entries, pre, config=QueryConfig(min_share=0.2))
    assert [e.id for e in low.entries] == [1, 2]
    assert low.shares[1] == pytest.approx(10 / 10.5) and low.shares[2] == pytest.approx(0.25)


def test_rank_by_share_step_then_confidence() -> None:
    a, b = make(1, "cup", 0.9), make(2, "cup", 0.5)
    shares = {1: 0.5, 2: 0.95}
    assert [e.id for e in rank_entries([a, b], shares)] == [2, 1]  # share steps 0.4 < 0.8
    shares = {1: 0.85, 2: 0.95}
    assert [e.id for e in rank_entries([a, b], shares)] == [1, 2]  # one step: C decides


def test_modifiers_rank_matching_entries_first_and_exclude_none() -> None:
    """"kitchen kettle": a label holding "kitchen" ranks first within a share step, and a
    plain "kettle" is still a candidate."""
    pre = LabelPreprocessor()
    plain = make(1, "kettle", 0.9)
    kitchen = make(2, "kitchen kettle", 0.2, labels={"kitchen kettle": 1.0, "kettle": 2.0})
    entries = {1: plain, 2: kitchen}
    index = LabelIndex()
    for e in entries.values():
        index.add_entry(e)
    result = query("kettle", [], index, entries, pre, preferences=("kitchen",))
    assert [e.id for e in result.entries] == [2, 1] and result.preferred == {2}
    assert [e.id for e in query("kettle", [], index, entries, pre).entries] == [1, 2]
    assert query("kettle", [], index, entries, pre, preferences=("", "red")).preferred == set()
