"""Goal query over the memory: KMP on word boundaries, ranked by confidence then distance.

An entry matches a query when the goal G or one of its synonyms Ḡ, normalised like labels,
occurs in the entry's normalised label S on word boundaries as its head, i.e. at its end
(paper §III-D: "desk" finds "green desk"; here "cup" does not find "cupboard" and "tv"
does not find "tv remote", see :func:`oval_ros.memory.kmp.names_head`). A term that is
refused by the label pre-processor (empty, too long, junk such as "wall") is not searched
and is reported.

Speed: :class:`LabelIndex` keeps label → entry ids and word → labels, so a term is run
through KMP only against the distinct labels holding its first word, and remembers each
(term, label) answer; a query then costs little more than sorting its hits.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

from oval_ros.memory.entry import MemoryEntry
from oval_ros.memory.kmp import names_head, prefix_function
from oval_ros.memory.preprocess import LabelPreprocessor


@dataclass(frozen=True)
class QueryResult:
    """Matching entries, best first; the terms searched; refused terms and their reasons."""

    entries: list[MemoryEntry]
    terms: tuple[str, ...]
    rejected: dict[str, str] = field(default_factory=dict)


@dataclass
class LabelIndex:
    """Inverted index of normalised labels for fast word-boundary queries."""

    ids_by_label: dict[str, set[int]] = field(default_factory=dict)
    labels_by_word: dict[str, set[str]] = field(default_factory=dict)
    _cache: dict[tuple[str, str], bool] = field(default_factory=dict)

    def add(self, entry_id: int, label: str) -> None:
        """Index one entry under its label."""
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
            for word in label.split():
                labels = self.labels_by_word[word]
                labels.discard(label)
                if not labels:
                    del self.labels_by_word[word]

    def matching_ids(self, term: str) -> set[int]:
        """Ids of entries whose label has ``term`` as its head (KMP-verified)."""
        words = term.split()
        if not words:
            return set()
        pi = prefix_function(term)
        found: set[int] = set()
        for label in self.labels_by_word.get(words[0], ()):
            key = (term, label)
            hit = self._cache.get(key)
            if hit is None:
                hit = self._cache[key] = names_head(label, term, pi)
            if hit:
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


def rank_entries(
    entries: Iterable[MemoryEntry], position: Sequence[float] | None = None
) -> list[MemoryEntry]:
    """Highest confidence first, then nearest to ``position`` (its first 2 or 3 axes)."""

    if position is None:
        return sorted(entries, key=lambda e: (-e.confidence, e.id))
    target = [float(c) for c in position]
    n = len(target)
    # tolist() then math.dist: about 3x faster than numpy element access per entry.
    return sorted(
        entries, key=lambda e: (-e.confidence, math.dist(target, e.position.tolist()[:n]), e.id)
    )


def query(
    goal: str,
    synonyms: Iterable[str],
    index: LabelIndex,
    entries: Mapping[int, MemoryEntry],
    preprocessor: LabelPreprocessor,
    position: Sequence[float] | None = None,
) -> QueryResult:
    """Entries whose label has G or any of Ḡ as its head, ranked by :func:`rank_entries`."""
    terms, rejected = query_terms(goal, synonyms, preprocessor)
    ids: set[int] = set()
    for term in terms:
        ids |= index.matching_ids(term)
    return QueryResult(rank_entries((entries[i] for i in ids), position), terms, rejected)
