"""Open-semantic pre-processing of auto-labeller labels and of goal queries (paper §III-C.1).

A raw label goes through three steps, and a query goes through the same ones so that both
sides of a KMP search speak one vocabulary:

1. validation of the raw string: empty, longer than ``max_length`` characters, or holding
   non-printable characters → refused with a reason;
2. normalisation: lowercase, every run of characters other than letters and digits becomes
   one space (this strips punctuation and collapses whitespace), then every word is made
   singular by a small rule set with exceptions (see :func:`singularise`);
3. the keyword filter of junk labels ("wall", "various objects", "living room"…), read
   from ``oval_ros/data/junk_labels.txt`` whose header documents the three rule kinds
   (whole label, head noun, any word).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

DATA_DIR = Path(__file__).resolve().parent.parent / "data"
DEFAULT_JUNK_FILE = DATA_DIR / "junk_labels.txt"

# Refusal reasons: fixed strings so the memory node can count and log them.
REASON_EMPTY = "label_empty"
REASON_TOO_LONG = "label_too_long"
REASON_NON_PRINTABLE = "label_non_printable"
REASON_JUNK = "label_junk"

_NON_WORD = re.compile(r"[^0-9a-z]+")

# Irregular plurals, and -ies / -ves / -oes words the rules would get wrong.
_IRREGULAR: dict[str, str] = {
    "people": "person", "men": "man", "women": "woman", "children": "child",
    "feet": "foot", "teeth": "tooth", "mice": "mouse", "geese": "goose",
    "knives": "knife", "wives": "wife", "lives": "life", "leaves": "leaf",
    "shelves": "shelf", "halves": "half", "loaves": "loaf", "scarves": "scarf",
    "wolves": "wolf", "calves": "calf", "thieves": "thief",
    "cookies": "cookie", "movies": "movie", "pies": "pie", "ties": "tie",
    "potatoes": "potato", "tomatoes": "tomato", "heroes": "hero", "echoes": "echo",
    "menus": "menu", "cacti": "cactus", "radii": "radius", "indices": "index",
    "matrices": "matrix", "vertices": "vertex", "dice": "die",
}
# Words that end in "s" but are not plurals, or have no singular worth using.
_INVARIANT: frozenset[str] = frozenset({
    "series", "species", "news", "scissors", "pants", "trousers", "jeans", "shorts",
    "glasses", "tongs", "pliers", "headphones", "earphones", "binoculars", "clothes",
    "stairs", "gas", "bus", "lens", "canvas", "atlas", "iris", "chaos", "mathematics",
    "this", "is", "was", "has", "its", "yes", "us", "as", "his", "hers", "plus",
})
_ES_ENDINGS = ("ches", "shes", "sses", "xes", "zzes")
_KEEP_ENDINGS = ("ss", "us", "is", "ous")


def singularise(word: str) -> str:
    """Singular of one lowercase word: exceptions first, then the suffix rules.

    Rules: ``-ies`` → ``-y`` (batteries → battery); ``-ches -shes -sses -xes -zzes`` drop
    ``es`` (benches → bench, boxes → box); otherwise a final ``s`` is dropped unless the word
    ends in ``ss``, ``us``, ``is`` or ``ous`` (glass, cactus, tennis, various). Words
    shorter than three letters are kept ("tvs" → "tv"; "bus", "gas" are exceptions).
    """
    if word in _IRREGULAR:
        return _IRREGULAR[word]
    if word in _INVARIANT or len(word) < 3 or not word.endswith("s"):
        return word
    if word.endswith("ies") and len(word) > 4:
        return word[:-3] + "y"
    if word.endswith(_ES_ENDINGS):
        return word[:-2]
    if word.endswith(_KEEP_ENDINGS):
        return word
    return word[:-1]


def normalise_label(text: str) -> str:
    """Lowercase, punctuation → space, whitespace collapsed, every word singular."""
    words = _NON_WORD.sub(" ", text.lower()).split()
    return " ".join(singularise(w) for w in words)


@dataclass(frozen=True)
class JunkFilter:
    """Keyword filter of junk labels: whole-label, head-noun and any-word rules."""

    labels: frozenset[str] = frozenset()
    heads: frozenset[str] = frozenset()
    words: frozenset[str] = frozenset()

    @classmethod
    def from_file(cls, path: Path = DEFAULT_JUNK_FILE) -> JunkFilter:
        """Read the rule file (format in its header); entries are normalised on load."""
        rules: dict[str, set[str]] = {"label": set(), "head": set(), "word": set()}
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            kind, _, rest = line.partition(" ")
            value = normalise_label(rest)
            if kind not in rules or not value:
                raise ValueError(f"{path}:{n}: expected '<label|head|word> <words>'")
            if kind != "label" and " " in value:
                raise ValueError(f"{path}:{n}: a {kind} rule takes one word")
            rules[kind].add(value)
        return cls(frozenset(rules["label"]), frozenset(rules["head"]),
                   frozenset(rules["word"]))

    def rule_for(self, label: str) -> str | None:
        """The rule that makes a normalised label junk ("head wall"), or None if it is kept."""
        if label in self.labels:
            return f"label {label}"
        words = label.split()
        if words and words[-1] in self.heads:
            return f"head {words[-1]}"
        for w in words:
            if w in self.words:
                return f"word {w}"
        return None


@dataclass(frozen=True)
class LabelConfig:
    """Label validation limits."""

    max_length: int = 64


@dataclass(frozen=True)
class LabelCheck:
    """Outcome of :meth:`LabelPreprocessor.check`: ``label`` is None when refused."""

    label: str | None
    reason: str | None = None
    detail: str = ""


@dataclass
class LabelPreprocessor:
    """Validation → normalisation → junk filter, for detections and queries alike."""

    config: LabelConfig = field(default_factory=LabelConfig)
    junk: JunkFilter = field(default_factory=JunkFilter.from_file)

    def check(self, raw: str) -> LabelCheck:
        """The normalised label, or the reason it is refused."""
        if not raw.strip():
            return LabelCheck(None, REASON_EMPTY, "empty label")
        if len(raw) > self.config.max_length:
            return LabelCheck(None, REASON_TOO_LONG,
                              f"{len(raw)} > {self.config.max_length} characters")
        if not raw.isprintable():
            return LabelCheck(None, REASON_NON_PRINTABLE, "non-printable character")
        label = normalise_label(raw)
        if not label:
            return LabelCheck(None, REASON_EMPTY, "no letters or digits")
        rule = self.junk.rule_for(label)
        if rule is not None:
            return LabelCheck(None, REASON_JUNK, f"junk rule '{rule}'")
        return LabelCheck(label)
