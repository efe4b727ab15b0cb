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

from oval_ros.memory.entry import MemoryEntry
from oval_ros.memory.kmp import names_head, prefix_function
from oval_ros.memory.preprocess import LabelPreprocessor, normalise_label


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
    terms, _ = query_terms(goal, synonyms, preprocessor)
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
    step = (config or QueryConfig()).share_step
    got = shares or {}
    # Confidences rarely tie, so distances are computed only inside ties: sorting by
    # (share step, preference, −C, id) first and then re-sorting each run of equal
    # (share step, preference, C) by (distance, id) gives the full order at a fraction of
    # the cost of a distance per entry (the query's cost at 10 k entries).
    items = list(entries)
    keyed = sorted([(-share_step_of(got.get(e.id, 1.0), step), e.id not in preferred,
                     -e.confidence, e.id, k) for k, e in enumerate(items)])
    out = [items[k[4]] for k in keyed]
    if position is None:
        return out
    target = [float(c) for c in position]
    n = len(target)
    start = 0
    for end in range(1, len(keyed) + 1):
        if end == len(keyed) or keyed[end][:3] != keyed[start][:3]:
            if end - start > 1:
                # tolist() then math.dist: about 3x faster than numpy element access.
                out[start:end] = sorted(out[start:end], key=lambda e: (
                    math.dist(target, e.position.tolist()[:n]), e.id))
            start = end
    return out


def preferred_ids(entries: Iterable[MemoryEntry], preferences: Sequence[str]
                  ) -> frozenset[int]:
    """Ids of entries with a label holding a preference as a whole word ("green" in
    "green cup", "kitchen" in "kitchen kettle"; normalised like labels, not junk-filtered:
    a room word is a fine modifier): they rank higher, no entry is excluded."""
    words = {w for p in preferences for w in normalise_label(p).split()}
    if not words:
        return frozenset()
    return frozenset(e.id for e in entries
                     if any(words & set(label.split()) for label in e.labels))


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
    of Ḡ as their head, ranked by :func:`rank_entries` (``preferences``: the goal's
    modifiers)."""
    cfg = config or QueryConfig()
    terms, rejected = query_terms(goal, synonyms, preprocessor)
    names = labels_naming(goal, synonyms, index, preprocessor)
    ids: set[int] = set()
    for label in names:
        ids |= index.ids_by_label[label]
    hits: list[MemoryEntry] = []
    kept: dict[int, float] = {}
    floor = cfg.min_share - 1e-12
    for i in ids:  # the share of evidence naming the query; this loop is its cost
        entry = entries[i]
        total = hit = 0.0
        for label, weight in entry.labels.items():
            total += weight
            if label in names:
                hit += weight
        share = hit / total if total > 0.0 else 0.0
        if share >= floor:
            hits.append(entry)
            kept[i] = share
    preferred = preferred_ids(hits, preferences)
    return QueryResult(rank_entries(hits, kept, position, cfg, preferred), terms, rejected,
                       kept, preferred)
