"""Goal parsing: what a person typed -> the object to find and its preferences (no ROS).

Rules, applied in this order (each one tested on its own in test/test_goal_parsing.py):

1. **Possessives**: a word ending in "'s" / "’s" / "s'" names an owner and is dropped
   ("Bob's mug" -> "mug"; "the kids' bed" -> "the bed").
2. **Normalisation** as for labels (:func:`oval_ros.goals.labels.normalise_label`):
   dotted abbreviations are joined first ("T.V." -> "tv", "w.c." -> "wc"); then
   lowercase; every run of characters other than letters and digits (punctuation,
   hyphens, whitespace) becomes one space ("night-stand" -> "night stand"); plural words
   become singular ("cups" -> "cup").
3. **Requests and politeness**: leading phrases that ask rather than name ("please",
   "find", "find me", "look for", "go to", "where is", "can you", "i need" ...) are
   stripped repeatedly, and "please" / "thanks" anywhere.
4. **Determiners and possessive pronouns** ("the", "a", "an", "my", "your", "this",
   "some" ...) are dropped anywhere.
5. **Head noun phrase**: the longest trailing run of words (at most ``MAX_HEAD_WORDS``)
   that ``known`` accepts (the lexicon's terms); else the longest trailing run of two or
   three words that ``known`` accepts written closed ("micro-wave" -> "microwave",
   "lap top" -> "laptop"); else the last word (English compounds put the head last:
   "garden gnome" is a gnome). The words
   before it are **modifiers** ("green", "kitchen", "small"): preferences that rank
   matching entries higher, never requirements ("kitchen kettle" finds a plain "kettle").
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass

from oval_ros.goals.labels import normalise_label

_POSSESSIVE = re.compile(r"\b[\w-]+(?:['’]s|s['’])(?=\s|$)", re.IGNORECASE)
_DOTTED = re.compile(r"(?<![\w.])(?:[a-z]\.){2,}(?![\w])", re.IGNORECASE)
REQUEST_PHRASES: tuple[str, ...] = (
    "can you please", "could you please", "would you please", "can you", "could you",
    "would you", "please", "go and find", "go find", "find me", "find", "locate", "look for",
    "search for", "go to", "take me to", "bring me to", "bring me", "show me", "get me",
    "where is", "where", "i need", "i want", "i am looking for", "i m looking for",
    "looking for", "navigate to", "head to", "drive to",
)
FILLER_WORDS: frozenset[str] = frozenset({"please", "thanks", "thank", "you", "now"})
MAX_HEAD_WORDS = 6
DETERMINERS: frozenset[str] = frozenset({
    "the", "a", "an", "my", "your", "our", "his", "her", "their", "its", "this", "that",
    "these", "those", "some", "any", "one",
})


@dataclass(frozen=True)
class ParsedGoal:
    """``text`` as typed; ``words`` after rules 1-4; ``head`` the object (rule 5, "" when
    nothing is left); ``modifiers`` the words before it."""

    text: str
    words: tuple[str, ...]
    head: str
    modifiers: tuple[str, ...]


def _strip_requests(words: list[str]) -> list[str]:
    changed = True
    while changed and words:
        changed = False
        for phrase in REQUEST_PHRASES:
            p = phrase.split()
            if words[: len(p)] == p and len(words) > len(p):
                words = words[len(p):]
                changed = True
                break
    return words


def parse_goal(text: str, known: Callable[[str], bool] = lambda _: False) -> ParsedGoal:
    """Parse a typed goal (module docstring); ``known`` says whether a normalised phrase is
    a lexicon term (the head may be several words: "remote control")."""
    without_owners = _POSSESSIVE.sub(" ", text)
    joined = _DOTTED.sub(lambda m: m.group(0).replace(".", "") + " ", without_owners)
    words = normalise_label(joined).split()
    words = _strip_requests(words)
    words = [w for w in words if w not in DETERMINERS and w not in FILLER_WORDS]
    if not words:
        return ParsedGoal(text, (), "", ())
    # Lexicon terms have a few words: only the last MAX_HEAD_WORDS are tried (bounded work
    # per goal, however long the text).
    first = max(0, len(words) - MAX_HEAD_WORDS)
    for start in range(first, len(words)):
        phrase = " ".join(words[start:])
        if known(phrase):
            return ParsedGoal(text, tuple(words), phrase, tuple(words[:start]))
    for start in range(max(first, len(words) - 3), len(words) - 1):
        closed = "".join(words[start:])
        if known(closed):
            return ParsedGoal(text, tuple(words), closed, tuple(words[:start]))
    return ParsedGoal(text, tuple(words), words[-1], tuple(words[:-1]))
