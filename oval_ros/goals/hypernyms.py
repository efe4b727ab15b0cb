"""A word the lexicon lacks, identified with a lexicon concept through WordNet (no ROS).

A hyponym of a concept is that concept for the robot: "paperback" is a book, "chiffonier"
a chest of drawers, "ficus" a plant. Two steps:

1. **Anchors**: each concept's own WordNet synsets. A term's senses are not all the
   concept's ("commode" is a toilet and a chiffonier, "plant" a factory first), so a
   synset anchors a concept only with evidence: it is the one sense of a term, or it holds
   two of the concept's terms, or it is a sense of a term within two hypernym links above
   another anchor (houseplant -> "plant, flora"); a concept left without any gets its
   canonical term's first sense. A synset anchoring two concepts anchors neither.
2. **Identification** of a word: each considered noun sense walks up its hypernyms
   (:meth:`WordNetLayer.levels`) to ``depth`` links; the nearest level holding anchors
   names the sense's concept (the most specific: a recliner is an armchair before it is a
   chair). Considered senses: the first, and of the next up to ``max_senses`` those with
   at least ``min_share`` of the word's tag counts (every one of them when WordNet has no
   counts for the word: nothing says which is meant). One concept over the considered
   senses identifies the word, if the first sense reaches it (a "pot" is a cooking pot
   before it is a potty); several leave it unidentified, with the competitors named.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

from oval_ros.goals.labels import normalise_label
from oval_ros.goals.synonyms import LexiconLayer, Sense, WordNetLayer

_PROPAGATION_LINKS = 2  # how far above an anchor a term's other sense still counts


@dataclass(frozen=True)
class Identification:
    """``concept``: the lexicon concept's canonical term, "" when none was singled out;
    ``reason``: why not (names the competing concepts when senses disagree);
    ``competitors``: when senses disagree, their concepts in sense order (the first
    sense's first), else empty."""

    concept: str
    reason: str = ""
    competitors: tuple[str, ...] = ()


class HypernymConcepts:
    """Identifies words with the concepts of one lexicon by WordNet hypernyms (module
    docstring); anchors are computed on first use (that loads WordNet)."""

    def __init__(self, lexicon: LexiconLayer, wordnet: WordNetLayer, depth: int = 4,
                 max_senses: int = 3, min_share: float = 0.2) -> None:
        if depth < 0 or max_senses < 1 or not 0.0 <= min_share <= 1.0:
            raise ValueError(f"need depth >= 0, max_senses >= 1, 0 <= min_share <= 1; got "
                             f"{depth}, {max_senses}, {min_share}")
        self.lexicon = lexicon
        self.wordnet = wordnet
        self.depth = depth
        self.max_senses = max_senses
        self.min_share = min_share

    @functools.cached_property
    def anchors(self) -> dict[int, str]:
        """Synset -> the one concept it anchors (module docstring, step 1)."""
        by_synset: dict[int, set[str]] = {}
        for group in self.lexicon.groups:
            for synset in self._concept_anchors(group):
                by_synset.setdefault(synset, set()).add(group[0])
        return {s: next(iter(cs)) for s, cs in by_synset.items() if len(cs) == 1}

    def _concept_anchors(self, group: tuple[str, ...]) -> set[int]:
        terms = set(group)
        senses = {t: [s.synset for s in self._term_senses(t)] for t in group}
        anchors = {s for ss in senses.values() for s in ss
                   if len(ss) == 1 or len(terms & self._terms(s)) >= 2}
        above = {s for a in anchors
                 for level in self.wordnet.levels(a, _PROPAGATION_LINKS)[1:] for s in level}
        anchors |= {s for ss in senses.values() for s in ss if s in above}
        first = senses[group[0]]
        return anchors or ({first[0]} if first else set())

    def _term_senses(self, term: str) -> tuple[Sense, ...]:
        """A lexicon term's senses; terms are singularised labels, so "chest of drawer"
        is WordNet's "chest of drawers"."""
        return next((ss for ss in (self.wordnet.senses(term + end) for end in ("", "s", "es"))
                     if ss), ())

    def _terms(self, synset: int) -> set[str]:
        return {normalise_label(n) for n in self.wordnet.lemmas(synset)}

    def considered(self, senses: tuple[Sense, ...]) -> tuple[Sense, ...]:
        """The senses that may be meant (module docstring, step 2)."""
        total = sum(s.tag_count for s in senses)
        later = senses[1: self.max_senses]
        if total:
            later = tuple(s for s in later if s.tag_count / total >= self.min_share)
        return (*senses[:1], *later)

    def sense_concepts(self, sense: Sense) -> set[str]:
        """The concepts at the nearest level above the sense that holds anchors."""
        for level in self.wordnet.levels(sense.synset, self.depth):
            found = {self.anchors[s] for s in level if s in self.anchors}
            if found:
                return found
        return set()

    def identify(self, word: str) -> Identification:
        """The one concept the word's considered senses lead to, else why none."""
        senses = self.wordnet.senses(word)
        if not senses:
            return Identification("", "not a WordNet noun")
        per_sense = [self.sense_concepts(s) for s in self.considered(senses)]
        first, found = per_sense[0], set().union(*per_sense)
        if found and not first:
            return Identification("", f"its first sense reaches no concept (later senses: "
                                      f"{', '.join(sorted(found))})")
        if len(found) == 1:
            return Identification(found.pop())
        if found:
            ordered = tuple(dict.fromkeys(c for cs in per_sense for c in sorted(cs)))
            return Identification("", f"senses disagree: {', '.join(sorted(found))}", ordered)
        return Identification("", f"no lexicon concept within {self.depth} hypernym links")
