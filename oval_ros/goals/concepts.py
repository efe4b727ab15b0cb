"""Which concept a memory label names, so an entry's top label S_i sums synonymous evidence.

An entry seen as "sofa" 3.1, "brown sofa" 2.3, "sectional couch" 1.6 and "coffee table" 4.1
(the table in front of it, caught in the same boxes) is a sofa: its sofa evidence is 7.0.
Counting each raw string apart would make it a coffee table. The concept of a label is the
lexicon group of its longest head term (the head-of-label rule of the queries: "brown
sectional couch" -> couch -> the sofa group; "tv remote" -> remote); a label whose head no
group holds is its own concept.
"""

from __future__ import annotations

from functools import lru_cache

from oval_ros.goals.synonyms import LexiconLayer


class LabelConcepts:
    """label (normalised) -> its concept (the canonical term of its lexicon group)."""

    def __init__(self, lexicon: LexiconLayer) -> None:
        self._lexicon = lexicon
        self._cache: dict[str, str] = {}

    def __call__(self, label: str) -> str:
        concept = self._cache.get(label)
        if concept is None:
            concept = self._cache[label] = self._lookup(label)
        return concept

    def _lookup(self, label: str) -> str:
        words = label.split()
        for start in range(len(words)):  # the longest head first
            group = self._lexicon.group(" ".join(words[start:]))
            if group:
                return group[0]
        return label


@lru_cache(maxsize=1)
def default_concepts() -> LabelConcepts:
    """The concepts of the shipped lexicon (loaded once per process)."""
    return LabelConcepts(LexiconLayer())
