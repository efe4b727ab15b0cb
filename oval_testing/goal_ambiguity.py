"""The embedding's ambiguity bound fitted on the development half of the fresh wording set.

Only ``load_wordings(FRESH_WORDINGS, "development")`` is read: the held-out half is never
seen here, so :data:`oval_ros.goals.embedding.EmbeddingConfig.ambiguous_margin` (the
shipped constant) owes nothing to it. The population is the one the bound acts on: the
development wordings (negatives included) that no layer before the embedding identifies
(lexicon, spelling, packaged WordNet), each with the embedding's nearest concept of its
phrase; those the calibrated rule accepts give (lead, right) pairs for
:func:`oval_ros.goals.embedding.fit_ambiguity_margin`.
"""

from __future__ import annotations

from dataclasses import dataclass

from oval_ros.goals.embedding import ConceptMatcher, fit_ambiguity_margin
from oval_ros.goals.labels import normalise_label
from oval_ros.goals.resolution import GoalResolver
from oval_ros.goals.synonyms import SynonymProvider, WordNetLayer
from oval_ros.goals.wordings import FRESH_WORDINGS, load_wordings


@dataclass(frozen=True)
class Lead:
    """One development wording that reaches the embedding: its nearest concept, the
    expected one ("" for a negative), the lead over the runner-up and the rule's verdict."""

    text: str
    concept: str
    expected: str
    runner_up: str
    score: float
    margin: float
    accepted: bool

    @property
    def right(self) -> bool:
        """Whether the nearest concept is the wording's category."""
        return self.concept == self.expected


def development_leads(matcher: ConceptMatcher | None = None) -> list[Lead]:
    """The development wordings the embedding decides (module docstring)."""
    provider = SynonymProvider(extra_layers=[WordNetLayer()])
    before = GoalResolver(provider)  # every layer but the embedding
    matcher = matcher or ConceptMatcher(SynonymProvider().lexicon.groups)
    out: list[Lead] = []
    for w in load_wordings(FRESH_WORDINGS, "development"):
        resolved = before.resolve(w.text)
        if resolved.via or not resolved.goal:
            continue
        m = matcher.nearest(" ".join(resolved.parsed.words))
        group = provider.lexicon.group(normalise_label(w.category)) if w.category else ()
        out.append(Lead(w.text, m.concept, group[0] if group else "", m.runner_up, m.score,
                        m.margin, m.accepted))
    return out


def fitted_margin(leads: list[Lead]) -> float:
    """The bound from the accepted leads."""
    return fit_ambiguity_margin([(lead.margin, lead.right) for lead in leads if lead.accepted])
