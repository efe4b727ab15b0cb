"""Goal query over the memory: KMP on word boundaries over each entry's label evidence.

An entry's labels are evidence, not its key (paper §I: "visual features as the indexing
key"): every label it was seen with keeps a weight. A label names a query when the goal G
or one of its synonyms Ḡ, normalised like labels, occurs in it on word boundaries as its
head, i.e. at its end (paper §III-D: "desk" finds "green desk"; here "cup" does not find
"cupboard" and "tv" does not find "tv remote", see :func:`oval_ros.memory.kmp.names_head`).
An entry is a candidate when the share of its evidence on labels naming the query is at
least ``min_share``: one called "potted plant" once and "vase" twenty times is a vase,
not a plant. Candidates rank by that share (in steps of ``share_step``, so that 0.95 and
1.0 tie), then confidence C, then distance. A term refused by the label pre-processor
(empty, too long, junk such as "wall") is not searched and is reported.

Speed: :class:`LabelIndex` keeps label → entry ids and word → labels, so a term is run
through KMP only against the distinct labels holding its first word, and remembers each
(term, label) answer; a query then costs little more than summing its hits' shares.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from operator import attrgetter

from oval_ros.goals.labels import LabelPreprocessor, normalise_label
from oval_ros.memory.entry import MemoryEntry
from oval_ros.memory.kmp import names_head, prefix_function


@dataclass(frozen=True)
class QueryConfig:
    """Candidate rule and ranking (see the module docstring)."""

    min_share: float = 0.3
    share_step: float = 0.2


@dataclass(frozen=True)
class QueryResult:
    """Matching entries, best first; each one's share of evidence naming the query (by id);
    the terms searched; refused terms and their reasons."""

    entries: list[MemoryEntry]
    terms: tuple[str, ...]
    rejected: dict[str, str] = field(default_factory=dict)
    shares: dict[int, float] = field(default_factory=dict)
    preferred: frozenset[int] = frozenset()


@dataclass
class LabelIndex:
    """Inverted index of normalised labels for fast word-boundary queries."""

    ids_by_label: dict[str, set[int]] = field(default_factory=dict)
    labels_by_word: dict[str, set[str]] = field(default_factory=dict)
    _cache: dict[tuple[str, str], bool] = field(default_factory=dict)

    def add_entry(self, entry: MemoryEntry) -> None:
        """Index an entry under every label of its evidence."""
        for label in entry.labels:
            self.add(entry.id, label)

    def remove_entry(self, entry: MemoryEntry) -> None:
        """Drop an entry from under every label of its evidence."""
        for label in entry.labels:
            self.remove(entry.id, label)

    def add(self, entry_id: int, label: str) -> None:
        """Index one entry under one label."""
        ids = self.ids_by_label.setdefault(label, set())
        if not ids:
            for word in label.split():
                self.labels_by_word.setdefault(word, set()).add(label)
        ids.add(entry_id)

    def remove(self, entry_id: int, label: str) -> None:
        """Drop one entry; a label with no entry left leaves the index."""
        ids = self.ids_by_label.get(label)
        if ids is None:
            return
        ids.discard(entry_id)
        if not ids:
            del self.ids_by_label[label]
            for word in set(label.split()):  # once per word: "cup cup" holds it twice
                labels = self.labels_by_word[word]
                labels.discard(label)
                if not labels:
                    del self.labels_by_word[word]

    def matching_labels(self, term: str) -> set[str]:
        """Indexed labels that have ``term`` as their head (KMP-verified)."""
        words = term.split()
        if not words:
            return set()
        pi = prefix_function(term)
        found: set[str] = set()
        for label in self.labels_by_word.get(words[0], ()):
            key = (term, label)
            hit = self._cache.get(key)
            if hit is None:
                hit = self._cache[key] = names_head(label, term, pi)
            if hit:
                found.add(label)
        return found

    def matching_ids(self, term: str) -> set[int]:
        """Ids of entries with a label that has ``term`` as its head."""
        found: set[int] = set()
        for label in self.matching_labels(term):
            found |= self.ids_by_label[label]
        return found


def query_terms(
    goal: str, synonyms: Iterable[str], preprocessor: LabelPreprocessor
) -> tuple[tuple[str, ...], dict[str, str]]:
    """Normalised, de-duplicated search terms (goal first) and the refused raw terms."""
    terms: list[str] = []
    rejected: dict[str, str] = {}
    for raw in [goal, *synonyms]:
        check = preprocessor.check(raw)
        if check.label is None:
            rejected[raw] = f"{check.reason}: {check.detail}"
        elif check.label not in terms:
            terms.append(check.label)
    return tuple(terms), rejected


def labels_naming(goal: str, synonyms: Iterable[str], index: LabelIndex,
                  preprocessor: LabelPreprocessor) -> set[str]:
    """Indexed labels that have the goal or a synonym as their head (what a rejection
    discounts and a query counts)."""
    return _labels_naming_terms(query_terms(goal, synonyms, preprocessor)[0], index)


def _labels_naming_terms(terms: Iterable[str], index: LabelIndex) -> set[str]:
    names: set[str] = set()
    for term in terms:
        names |= index.matching_labels(term)
    return names


def share_step_of(share: float, step: float) -> float:
    """``share`` rounded down to a multiple of ``step`` (the rank key before C)."""
    return math.floor(share / step + 1e-9) * step


def rank_entries(
    entries: Iterable[MemoryEntry],
    shares: Mapping[int, float] | None = None,
    position: Sequence[float] | None = None,
    config: QueryConfig | None = None,
    preferred: frozenset[int] = frozenset(),
) -> list[MemoryEntry]:
    """Largest share first (in ``share_step`` steps), then the ``preferred`` ones (their
    labels hold a goal modifier), then highest confidence, then nearest to ``position``
    (its first 2 or 3 axes), then id."""
    got = shares or {}
    buckets: _Buckets = {}
    for e in entries:
        buckets.setdefault((got.get(e.id, 1.0), e.id not in preferred), []).append(e)
    return _ordered(buckets, (config or QueryConfig()).share_step, position)


# Entries by (share, not preferred): the query's cost at 10 k entries is its order, so it
# is built from cheap steps: a few buckets (shares repeat), merged into one group per rank
# key before C (−share step, not preferred); each group sorted by id and then, stably, by C
# descending (attribute keys, no tuple comparisons); distances are computed only inside
# runs of equal C, which are rare.
_Buckets = dict[tuple[float, bool], list[MemoryEntry]]
_ID = attrgetter("id")
_CONFIDENCE = attrgetter("confidence")


def _ordered(buckets: _Buckets, step: float, position: Sequence[float] | None
             ) -> list[MemoryEntry]:
    groups: dict[tuple[float, bool], list[MemoryEntry]] = {}
    for (share, not_preferred), bucket in buckets.items():
        groups.setdefault((-share_step_of(share, step), not_preferred), []).extend(bucket)
    target = None if position is None else [float(c) for c in position]
    out: list[MemoryEntry] = []
    for key in sorted(groups):
        group = groups[key]
        group.sort(key=_ID)
        group.sort(key=_CONFIDENCE, reverse=True)  # stable: equal C stay in id order
        if target is not None:
            _order_ties_by_distance(group, target)
        out.extend(group)
    return out


def _order_ties_by_distance(group: list[MemoryEntry], target: list[float]) -> None:
    """Re-sort each run of equal confidence in ``group`` by (distance to ``target``, id)."""
    confidences = [e.confidence for e in group]
    if len(set(confidences)) == len(confidences):
        return
    n = len(target)
    start = 0
    for end in range(1, len(group) + 1):
        if end == len(group) or confidences[end] != confidences[start]:
            if end - start > 1:
                # tolist() then math.dist: about 3x faster than numpy element access.
                group[start:end] = sorted(group[start:end], key=lambda e: (
                    math.dist(target, e.position.tolist()[:n]), e.id))
            start = end


def preference_words(preferences: Iterable[str]) -> set[str]:
    """The words of the goal's modifiers, normalised like labels (not junk-filtered: a room
    word is a fine modifier)."""
    return {w for p in preferences for w in normalise_label(p).split()}


def is_preferred(entry: MemoryEntry, words: set[str]) -> bool:
    """Whether a label of the entry holds a preference word as a whole word ("green" in
    "green cup", "kitchen" in "kitchen kettle"): it ranks higher, no entry is excluded."""
    return any(not words.isdisjoint(label.split()) for label in entry.labels)


def query(
    goal: str,
    synonyms: Iterable[str],
    index: LabelIndex,
    entries: Mapping[int, MemoryEntry],
    preprocessor: LabelPreprocessor,
    position: Sequence[float] | None = None,
    config: QueryConfig | None = None,
    preferences: Sequence[str] = (),
) -> QueryResult:
    """Entries with at least ``min_share`` of their evidence on labels that have G or any
    of Ḡ as their head, ranked as :func:`rank_entries` ranks them (``preferences``: the
    goal's modifiers)."""
    cfg = config or QueryConfig()
    terms, rejected = query_terms(goal, synonyms, preprocessor)
    names = _labels_naming_terms(terms, index)
    ids: set[int] = set()
    for label in names:
        ids |= index.ids_by_label[label]
    words = preference_words(preferences)
    kept: dict[int, float] = {}
    preferred: set[int] = set()
    buckets: _Buckets = {}
    floor = cfg.min_share - 1e-12
    # One pass: the share of evidence naming the query, the candidate rule and the rank
    # bucket; this loop and the groups' sorts are the query's cost.
    for i in ids:
        entry = entries[i]
        total = hit = 0.0
        for label, weight in entry.labels.items():
            total += weight
            if label in names:
                hit += weight
        share = hit / total if total > 0.0 else 0.0
        if share >= floor:
            kept[i] = share
            liked = bool(words) and is_preferred(entry, words)
            if liked:
                preferred.add(i)
            buckets.setdefault((share, not liked), []).append(entry)
    return QueryResult(_ordered(buckets, cfg.share_step, position), terms, rejected, kept,
                       frozenset(preferred))
