"""One resolution of a goal, made once and used by every component (no ROS).

A typed goal is parsed (:mod:`oval_ros.goals.parsing`), its head looked up in the synonym
layers, and the result is a :class:`ResolvedGoal`: the goal every component searches for
(the lexicon group's canonical term when the lexicon knows the head, so "WC", "lavatory"
and "toilet" are one goal, and the co-occurrence term o_s, the memory query, verification
and the status all see "toilet"), its synonyms in one fixed order (the group's), the
layer that supplied each term, the modifiers kept as preferences, and whether any layer
knew the goal at all (an unknown goal is still searched for, as open vocabulary, and
flagged).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from oval_ros.goals.parsing import ParsedGoal, parse_goal
from oval_ros.memory.synonyms import SynonymProvider

PARSED = "parsed"  # the layer name of the head itself


@dataclass(frozen=True)
class ResolvedGoal:
    """``goal``: what is searched for ("" when nothing was left to search for);
    ``synonyms``: the other terms, fixed order; ``sources``: term -> layer; ``known``:
    some layer knew the head; ``skipped``: layer -> why it did not answer."""

    parsed: ParsedGoal
    goal: str
    synonyms: tuple[str, ...]
    sources: dict[str, str]
    known: bool
    skipped: dict[str, str] = field(default_factory=dict)

    @property
    def terms(self) -> tuple[str, ...]:
        """The goal first, then its synonyms."""
        return (self.goal, *self.synonyms) if self.goal else ()

    @property
    def modifiers(self) -> tuple[str, ...]:
        """Preferences from the typed text ("green", "kitchen")."""
        return self.parsed.modifiers

    def describe(self) -> str:
        """One line of what was understood, for the status and the log."""
        if not self.goal:
            return f"nothing to search for in {self.parsed.text!r}"
        layers = sorted(set(self.sources.values()))
        text = (f"{self.parsed.text!r} -> {self.goal!r}"
                + (f" (modifiers {', '.join(self.modifiers)})" if self.modifiers else "")
                + f", {len(self.synonyms)} synonyms from {', '.join(layers)}")
        return text if self.known else text + "; unknown to every layer: searched as typed"


class GoalResolver:
    """Parses and resolves goals with one synonym provider."""

    def __init__(self, provider: SynonymProvider | None = None) -> None:
        self.provider = provider or SynonymProvider()

    def resolve(self, text: str) -> ResolvedGoal:
        """The goal's one resolution (module docstring)."""
        lexicon = self.provider.lexicon
        parsed = parse_goal(text, lexicon.knows)
        if not parsed.head:
            return ResolvedGoal(parsed, "", (), {}, False)
        expansion = self.provider.expand(parsed.head)
        # The group only when the provider's lexicon answered (a provider may answer none).
        group = lexicon.group(parsed.head) if lexicon.name in expansion.layers else ()
        goal = group[0] if group else expansion.goal
        ordered = [*group] if group else [expansion.goal]
        sources = dict.fromkeys(ordered, lexicon.name) if group else {expansion.goal: PARSED}
        for term in expansion.synonyms:
            if term not in sources:
                ordered.append(term)
                sources[term] = expansion.sources.get(term, PARSED)
        synonyms = tuple(t for t in ordered if t != goal)
        return ResolvedGoal(parsed, goal, synonyms, sources, bool(expansion.layers),
                            dict(expansion.skipped))
