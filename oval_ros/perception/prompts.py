"""What the detector is asked to find (no ROS): the active goal's words first, then the
tagging vocabulary.

An open-vocabulary detector is text-prompted, so the goal the user typed and the terms the
memory node resolved it to must reach it; the tagging vocabulary keeps the memory filling
with everything else while the robot searches. The vocabulary entry :data:`LEXICON`
stands for the concept names of the curated lexicon (``oval_ros/data/lexicon.yaml``, read
through :class:`oval_ros.goals.synonyms.LexiconLayer`), so the list is not copied here.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

from oval_ros.goals.synonyms import DEFAULT_LEXICON, LexiconLayer
from oval_ros.perception.boxes import MAX_LABEL_CHARS

# The vocabulary entry that stands for every concept name of the lexicon.
LEXICON = "lexicon:"
# Most prompts sent with one image, and most of them taken from a goal: a prompt list is
# text the model reads with every frame.
MAX_PROMPTS = 256
MAX_GOAL_TERMS = 32


def clean_term(term: object) -> str | None:
    """A prompt as sent (whitespace collapsed, lower case), or None when it is no
    non-empty string of at most MAX_LABEL_CHARS characters."""
    if not isinstance(term, str):
        return None
    text = " ".join(term.lower().split())
    return text if 0 < len(text) <= MAX_LABEL_CHARS else None


def lexicon_concepts(path: Path = DEFAULT_LEXICON) -> list[str]:
    """The lexicon's concept names (each group's canonical term), in file order."""
    return [group[0] for group in LexiconLayer(path).groups]


def expand_vocabulary(entries: Sequence[str], lexicon: Path = DEFAULT_LEXICON) -> list[str]:
    """The vocabulary parameter's entries with :data:`LEXICON` replaced by the lexicon's
    concept names; blank entries are left out (``[""]`` means no fixed vocabulary)."""
    out: list[str] = []
    for entry in entries:
        if entry.strip() == LEXICON:
            out.extend(lexicon_concepts(lexicon))
        elif entry.strip():
            out.append(entry)
    return out


def goal_terms(goal: str, terms: Iterable[object]) -> tuple[list[str], int]:
    """The words of an active goal: the typed text, then its resolved terms (at most
    MAX_GOAL_TERMS); and how many were unusable (not text, blank or overlong)."""
    kept: list[str] = []
    bad = 0
    for term in [goal, *terms]:
        text = clean_term(term)
        if text is None:
            bad += 1
        elif len(kept) < MAX_GOAL_TERMS:
            kept.append(text)
        else:
            bad += 1
    return kept, bad


def prompt_list(goal: Iterable[str], vocabulary: Iterable[str]) -> tuple[str, ...]:
    """Goal terms first, then the vocabulary, each once, at most MAX_PROMPTS."""
    seen: dict[str, None] = {}
    for term in [*goal, *vocabulary]:
        text = clean_term(term)
        if text is not None and len(seen) < MAX_PROMPTS:
            seen.setdefault(text)
    return tuple(seen)
