"""The goal-wording set and how well a resolver maps it onto categories (no ROS).

The set (``oval_ros/data/goal_wordings.yaml``, format in its header) holds wordings of the
simulator's categories and negatives that name none. A wording is *right* when the resolver
identifies the category's lexicon concept, *wrong* (a false match) when it identifies
another one or identifies a negative with any concept, *ambiguous* when the resolution
names several competing concepts (all are searched for; see
:mod:`oval_ros.goals.resolution`), *unresolved* when no layer identifies a concept (the goal
is then searched for as typed).
"""

from __future__ import annotations

import random
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import yaml

from oval_ros.goals.labels import DATA_DIR, normalise_label
from oval_ros.goals.resolution import GoalResolver, ResolvedGoal

DEFAULT_WORDINGS = DATA_DIR / "goal_wordings.yaml"
# Written for generalisation before any tuning against it, in two halves (its header).
FRESH_WORDINGS = DATA_DIR / "goal_wordings_fresh.yaml"
SPLITS = ("development", "held_out")


@dataclass(frozen=True)
class Wording:
    """A typed goal, the category it names (None for a negative), its kind and the half of
    its set it belongs to ("" for a set without halves)."""

    text: str
    category: str | None
    kind: str
    split: str = ""


def load_wordings(path: Path = DEFAULT_WORDINGS, split: str | None = None) -> list[Wording]:
    """The set's wordings, then its negatives (kind "negative"); only those of ``split``
    ("development" or "held_out") when given."""
    if split is not None and split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, not {split!r}")
    raw = yaml.safe_load(path.read_text(encoding="utf-8"))
    out = [Wording(str(w["text"]), str(cat), str(w["kind"]), str(w.get("split", "")))
           for cat, items in raw["wordings"].items() for w in items]
    for n in raw.get("negatives", []):
        text, half = (n["text"], n.get("split", "")) if isinstance(n, dict) else (n, "")
        out.append(Wording(str(text), None, "negative", str(half)))
    return out if split is None else [w for w in out if w.split == split]


@dataclass(frozen=True)
class WordingResult:
    """One wording's resolution and its verdict: "right", "wrong", "ambiguous" or
    "unresolved"."""

    wording: Wording
    resolved: ResolvedGoal
    verdict: str


def judge(resolver: GoalResolver, wording: Wording) -> WordingResult:
    """Resolve one wording and compare its concept with the category's."""
    resolved = resolver.resolve(wording.text)
    if not resolved.via:
        return WordingResult(wording, resolved, "unresolved")
    if resolved.ambiguous:
        return WordingResult(wording, resolved, "ambiguous")
    if wording.category is None:
        return WordingResult(wording, resolved, "wrong")
    lexicon = resolver.provider.lexicon
    expected = lexicon.group(normalise_label(wording.category))
    right = bool(expected) and resolved.goal == expected[0]
    return WordingResult(wording, resolved, "right" if right else "wrong")


@dataclass(frozen=True)
class WordingSummary:
    """Shares over the category wordings (negatives only count as false matches);
    ``ambiguous``: wordings resolved as ambiguous, ``ambiguous_right`` those of them whose
    category is among the competing concepts, ``negatives_ambiguous`` the negatives."""

    n: int
    right: int
    wrong: int
    negatives: int
    negatives_matched: int
    right_by_layer: dict[str, int]
    right_by_kind: dict[str, tuple[int, int]]
    ambiguous: int = 0
    ambiguous_right: int = 0
    negatives_ambiguous: int = 0

    @property
    def false_matches(self) -> int:
        """Wordings resolved to a wrong category plus negatives resolved to any (or
        found ambiguous between some)."""
        return self.wrong + self.negatives_matched + self.negatives_ambiguous


def summarise(results: Sequence[WordingResult]) -> WordingSummary:
    """Counts per verdict, per layer of the right ones and per kind (right, total)."""
    positives = [r for r in results if r.wording.category is not None]
    negatives = [r for r in results if r.wording.category is None]
    kinds: dict[str, list[int]] = {}
    for r in positives:
        k = kinds.setdefault(r.wording.kind, [0, 0])
        k[0] += r.verdict == "right"
        k[1] += 1
    return WordingSummary(
        len(positives), sum(r.verdict == "right" for r in positives),
        sum(r.verdict == "wrong" for r in positives), len(negatives),
        sum(r.verdict == "wrong" for r in negatives),
        dict(Counter(r.resolved.via for r in positives if r.verdict == "right")),
        {k: (v[0], v[1]) for k, v in sorted(kinds.items())},
        sum(r.verdict == "ambiguous" for r in positives),
        sum(r.verdict == "ambiguous" and normalise_label(str(r.wording.category))
            in r.resolved.competing for r in positives),
        sum(r.verdict == "ambiguous" for r in negatives))


def wording_for(category: str, wordings: Sequence[Wording], rng: random.Random) -> str:
    """A random wording of ``category`` (the category's own name when the set has none)."""
    options = [w.text for w in wordings if w.category == category]
    return rng.choice(options) if options else category
