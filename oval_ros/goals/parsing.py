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
6. **Prepositional phrases keep the container as head**: when the head rule 5 found lies
   after a preposition ("shelf of books", "vase with roses", "cup on the table"), the
   object is what comes before it: a quantity noun before "of" names its contents
   ("stack of books" -> book); for "of" / "for", the compound "<content> <container>" is
   the head when it is a term ("shelf of books" -> "book shelf"); otherwise the head is
   found in the words before the preposition (trailing "full" / "filled" dropped), and the
   words after it become modifiers ("bed with a blue blanket" -> bed; blue, blanket). A
   term that spans the preposition stays whole ("chest of drawers"), and a hyphenated
   word holding one is a single modifier ("walk-in shower" -> shower; walkin).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass

from oval_ros.goals.labels import normalise_label

_POSSESSIVE = re.compile(r"\b[\w-]+(?:['’]s|s['’])(?=\s|$)", re.IGNORECASE)
_DOTTED = re.compile(r"(?<![\w.])(?:[a-z]\.){2,}(?![\w])", re.IGNORECASE)
# A hyphenated word with a preposition in it is one modifier ("walk-in", "built-in"), not a
# prepositional phrase (rule 6).
_HYPHEN_PREPOSITION = re.compile(r"\b(\w+)-(in|on|of|for|with|by)\b", re.IGNORECASE)
REQUEST_PHRASES: tuple[str, ...] = (
    "can you please", "could you please", "would you please", "can you", "could you",
    "would you", "please", "go and find", "go find", "find me", "find", "locate", "look for",
    "search for", "go to", "take me to", "bring me to", "bring me", "show me", "get me",
    "where is", "where", "i need", "i want", "i am looking for", "i m looking for",
    "looking for", "navigate to", "head to", "drive to",
)
FILLER_WORDS: frozenset[str] = frozenset({"please", "thanks", "thank", "you", "now"})
MAX_HEAD_WORDS = 6
PREPOSITIONS: frozenset[str] = frozenset({
    "of", "for", "with", "in", "on", "near", "by", "under", "beside", "behind", "containing",
})
CONTENT_PREPOSITIONS: frozenset[str] = frozenset({"of", "for"})
QUANTITY_NOUNS: frozenset[str] = frozenset({
    "stack", "pile", "heap", "bunch", "set", "pair", "couple", "lot", "collection", "row",
    "bundle",
})
_FULL = frozenset({"full", "filled"})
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
    without_owners = _HYPHEN_PREPOSITION.sub(r"\1\2", _POSSESSIVE.sub(" ", text))
    joined = _DOTTED.sub(lambda m: m.group(0).replace(".", "") + " ", without_owners)
    words = normalise_label(joined).split()
    words = _strip_requests(words)
    words = [w for w in words if w not in DETERMINERS and w not in FILLER_WORDS]
    if not words:
        return ParsedGoal(text, (), "", ())
    start, head = _head(words, known)
    at = next((i for i in range(1, len(words) - 1) if words[i] in PREPOSITIONS), None)
    if at is None or start <= at:  # no preposition before the head, or a term spans it
        return ParsedGoal(text, tuple(words), head, tuple(words[:start]))
    container, contents = words[:at], words[at + 1:]
    while len(container) > 1 and container[-1] in _FULL:
        container = container[:-1]
    if container[-1] in QUANTITY_NOUNS and words[at] == "of":
        c_start, c_head = _head(contents, known)
        return ParsedGoal(text, tuple(words), c_head, tuple(container[:-1] + contents[:c_start]))
    if words[at] in CONTENT_PREPOSITIONS:
        compound = f"{contents[-1]} {container[-1]}"
        for term in (compound, compound.replace(" ", "")):
            if known(term):
                return ParsedGoal(text, tuple(words), term, tuple(container[:-1]))
    c_start, c_head = _head(container, known)
    return ParsedGoal(text, tuple(words), c_head, tuple(container[:c_start] + contents))


def _head(words: list[str], known: Callable[[str], bool]) -> tuple[int, str]:
    """Rule 5 on non-empty ``words``: (index where the head starts, the head)."""
    # Lexicon terms have a few words: only the last MAX_HEAD_WORDS are tried (bounded work
    # per goal, however long the text).
    first = max(0, len(words) - MAX_HEAD_WORDS)
    for start in range(first, len(words)):
        phrase = " ".join(words[start:])
        if known(phrase):
            return start, phrase
    for start in range(max(first, len(words) - 3), len(words) - 1):
        closed = "".join(words[start:])
        if known(closed):
            return start, closed
    return len(words) - 1, words[-1]
