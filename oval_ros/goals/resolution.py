"""One resolution of a goal, made once and used by every component (no ROS).

A typed goal is parsed (:mod:`oval_ros.goals.parsing`) and its head identified with a
lexicon concept by the first of these that answers (``via``):

1. ``lexicon``: the head is a lexicon term;
2. ``spelling``: after correcting typing mistakes against the lexicon's words
   (:mod:`oval_ros.goals.spelling`; words WordNet knows are never corrected);
3. ``wordnet``: the head's WordNet senses, or their hypernyms up to ``wordnet_depth``
   links above, lead to exactly one lexicon concept ("paperback" -> book, "ficus" -> potted
   plant; senses that disagree leave the head unidentified, the skipped reason naming the
   competitors: :mod:`oval_ros.goals.hypernyms`); WordNet only identifies the concept, the
   search is the concept's terms;
4. ``embedding``: the head phrase's nearest concept by text embedding, when the calibrated
   rule accepts it (:mod:`oval_ros.goals.embedding`).

A resolution the evidence does not single out is **ambiguous** (``competing``: the
concepts, in order of evidence): WordNet senses that disagree (the first sense's concept
first); an embedding match, accepted or refused only for its lead, whose runner-up is
within ``ambiguous_margin`` (the two); a phrase nearest one concept whose head, near
enough by the threshold, is nearest another (the phrase's, then the head's). The goal is
then the first concept and :meth:`GoalResolver.search` searches for every competing
concept's terms, so the robot looks for all candidates; verification asks for the typed
goal's own evidence (:mod:`oval_ros.navigation.verification`).

The result is a :class:`ResolvedGoal`: the goal every component searches for (the
concept's canonical term, so "WC", "lavatory", "toliet" and "toilet" are one goal, and the
co-occurrence term o_s, the memory query, verification and the status all see "toilet"),
its synonyms in one fixed order (the group's, then the other layers'), the layer that
supplied each term, the modifiers kept as preferences, and whether any layer knew the goal
at all (an unknown goal is still searched for as typed, open vocabulary, and flagged).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from oval_ros.goals.embedding import ConceptMatch, ConceptMatcher, EmbeddingUnavailableError
from oval_ros.goals.hypernyms import HypernymConcepts
from oval_ros.goals.parsing import ParsedGoal, parse_goal
from oval_ros.goals.spelling import SpellingCorrector
from oval_ros.goals.synonyms import LayerUnavailableError, SynonymProvider, WordNetLayer

PARSED = "parsed"  # the layer name of the head itself


@dataclass(frozen=True)
class ResolvedGoal:
    """``goal``: what is searched for ("" when nothing was left to search for);
    ``synonyms``: the other terms, fixed order; ``sources``: term -> layer; ``known``:
    some layer knew the head; ``skipped``: layer -> why it did not answer; ``via``: the
    layer that identified the concept ("" when none did); ``corrected``: the head after
    spelling correction (or the embedding's nearest term), "" when unchanged;
    ``competing``: the concepts that competed, in order of evidence, empty when the
    evidence singled one out (module docstring)."""

    parsed: ParsedGoal
    goal: str
    synonyms: tuple[str, ...]
    sources: dict[str, str]
    known: bool
    skipped: dict[str, str] = field(default_factory=dict)
    via: str = ""
    corrected: str = ""
    competing: tuple[str, ...] = ()

    @property
    def ambiguous(self) -> bool:
        """Whether the evidence left several concepts (``competing``)."""
        return len(self.competing) > 1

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
        how = f" (via {self.via}" + (f" from {self.corrected!r}" if self.corrected else "")
        text = (f"{self.parsed.text!r} -> {self.goal!r}" + (how + ")" if self.via else "")
                + (f" (modifiers {', '.join(self.modifiers)})" if self.modifiers else "")
                + f", {len(self.synonyms)} synonyms from {', '.join(layers)}")
        if self.ambiguous:
            text += (f"; ambiguous between {', '.join(self.competing[:-1])} and "
                     f"{self.competing[-1]}: all are searched for")
        return text if self.known else text + "; unknown to every layer: searched as typed"


@dataclass(frozen=True)
class GoalSearch:
    """A goal as it is searched for: its one resolution and what the request and the
    memory added to it. ``terms``: the resolved goal first, then its synonyms, the
    request's synonyms and the memory labels the embedding found similar (raw: the memory
    normalises them); ``sources``: the layers that supplied them and why a layer did not
    answer. The memory node's query and the in-process harness both make it with
    :meth:`GoalResolver.search`; the navigation node gets it back whole in the query's
    answer (terms, modifiers, known)."""

    resolved: ResolvedGoal
    terms: tuple[str, ...]
    sources: tuple[str, ...]

    @property
    def modifiers(self) -> tuple[str, ...]:
        """The resolution's modifiers (after spelling correction): preferences."""
        return self.resolved.modifiers

    @property
    def known(self) -> bool:
        """Whether some layer knew the goal (an unknown one is searched for as typed)."""
        return self.resolved.known

    @property
    def competing(self) -> tuple[str, ...]:
        """The concepts the resolution could not choose between (empty: it chose)."""
        return self.resolved.competing

    def describe(self) -> str:
        """The resolution's one line (:meth:`ResolvedGoal.describe`)."""
        return self.resolved.describe()


class GoalResolver:
    """Parses and resolves goals with one synonym provider, a spelling corrector over the
    lexicon's words, the provider's WordNet layer (if any) for hyponyms of the lexicon's
    concepts (``wordnet_depth`` hypernym links, ``wordnet_senses`` and
    ``wordnet_min_share``: :class:`HypernymConcepts`) and an optional embedding matcher
    (module docstring)."""

    def __init__(self, provider: SynonymProvider | None = None,
                 concepts: ConceptMatcher | None = None, spelling: bool = True,
                 wordnet_depth: int = 4, wordnet_senses: int = 3,
                 wordnet_min_share: float = 0.2) -> None:
        self.provider = provider or SynonymProvider()
        lexicon = self.provider.lexicon
        wordnet = next((la for la in self.provider.extra_layers
                        if isinstance(la, WordNetLayer)), None)
        self.spelling = SpellingCorrector(
            {w for g in lexicon.groups for t in g for w in t.split()},
            is_word=self._wordnet_knows(wordnet)) if spelling else None
        self.hypernyms = None if wordnet is None else HypernymConcepts(
            lexicon, wordnet, wordnet_depth, wordnet_senses, wordnet_min_share)
        self.concepts = concepts

    @staticmethod
    def _wordnet_knows(wordnet: WordNetLayer | None) -> Callable[[str], bool] | None:
        """WordNet's "is this an English word" (a failing WordNet knows nothing)."""
        if wordnet is None:
            return None

        def knows(word: str) -> bool:
            try:
                return wordnet.knows(word)
            except LayerUnavailableError:
                return False
        return knows

    def resolve(self, text: str) -> ResolvedGoal:
        """The goal's one resolution (module docstring)."""
        lexicon = self.provider.lexicon
        parsed = parse_goal(text, lexicon.knows)
        if not parsed.head:
            return ResolvedGoal(parsed, "", (), {}, False)
        via, corrected = ("lexicon", "") if lexicon.knows(parsed.head) else ("", "")
        if not via and self.spelling is not None:
            words, changes = self.spelling.correct(parsed.words)
            if changes:
                fixed = parse_goal(" ".join(words), lexicon.knows)
                if lexicon.knows(fixed.head):
                    parsed = ParsedGoal(text, fixed.words, fixed.head, fixed.modifiers)
                    via, corrected = "spelling", fixed.head
        expansion = self.provider.expand(parsed.head)
        group = lexicon.group(parsed.head) if via else ()
        skipped = dict(expansion.skipped)
        competing: tuple[str, ...] = ()
        if not group and self.hypernyms is not None and "wordnet" in expansion.layers:
            found = self.hypernyms.identify(parsed.head)
            if found.concept or found.competitors:
                competing = found.competitors
                group = lexicon.group(found.concept or competing[0])
                via = "wordnet"
            else:
                skipped["wordnet"] = f"no concept identified: {found.reason}"
        if not group and self.concepts is not None:
            matched = self._embedding_match(" ".join(parsed.words), skipped)
            if matched is not None:
                match, competing = matched
                group, via, corrected = lexicon.group(match.concept), "embedding", match.term
        goal = group[0] if group else expansion.goal
        ordered = [*group] if group else [expansion.goal]
        sources = dict.fromkeys(ordered, via) if group else {expansion.goal: PARSED}
        # For a head the lexicon does not know, the other layers' answers only identified
        # the concept: once identified, the search is the concept's terms, as for its own
        # name ("john"'s WordNet lemmas "stool" and "pot" would find chairs and plants).
        extras = expansion.synonyms if not group or lexicon.knows(parsed.head) else ()
        for term in extras:
            if term not in sources:
                ordered.append(term)
                sources[term] = expansion.sources.get(term, PARSED)
        synonyms = tuple(t for t in ordered if t != goal)
        known = bool(group) or bool(expansion.layers)
        return ResolvedGoal(parsed, goal, synonyms, sources, known, skipped, via, corrected,
                            competing)

    def search(self, text: str, requested: Sequence[str] = (),
               labels: Sequence[str] = ()) -> GoalSearch:
        """``text`` resolved once, with the ``requested`` synonyms and those of the memory's
        ``labels`` the embedding finds similar (:meth:`similar_labels`) as further terms;
        an ambiguous goal's competing concepts' terms follow its own."""
        resolved = self.resolve(text)
        if not resolved.goal:
            return GoalSearch(resolved, (), ())
        lexicon = self.provider.lexicon
        rivals = [t for c in resolved.competing[1:] for t in lexicon.group(c)]
        similar = self.similar_labels(resolved, list(labels))
        sources = [*dict.fromkeys(resolved.sources.values()),
                   *(f"{layer} skipped: {why}" for layer, why in resolved.skipped.items())]
        if requested:
            sources.append("request")
        if similar:
            sources.append(f"embedding: {len(similar)} similar memory labels")
        terms = dict.fromkeys((*resolved.terms, *rivals, *requested, *similar))
        return GoalSearch(resolved, tuple(terms), tuple(sources))

    def _embedding_match(self, phrase: str, skipped: dict[str, str]
                         ) -> tuple[ConceptMatch, tuple[str, ...]] | None:
        """The phrase's concept match and the concepts competing with it (empty when it
        stands alone), or None (why in ``skipped``)."""
        assert self.concepts is not None
        try:
            match = self.concepts.nearest(phrase)
        except EmbeddingUnavailableError as exc:
            skipped[self.concepts.name] = str(exc)
            return None
        if not (match.accepted or match.close):
            skipped[self.concepts.name] = (f"nearest {match.concept!r} at {match.score:.2f} "
                                           f"(lead {match.margin:.2f}) is below the rule")
            return None
        # The head decides what the object is: modifiers alone cannot make a
        # "refrigerator magnet" a fridge; a head near a concept of its own competes.
        head = phrase.split()[-1]
        if head != phrase:
            own = self.concepts.nearest(head)
            if own.concept != match.concept:
                if own.score >= self.concepts.config.threshold:
                    return match, (match.concept, own.concept)
                skipped[self.concepts.name] = (f"the phrase is nearest {match.concept!r} but "
                                               f"its head {head!r} is not")
                return None
        # Accepted or refused only for its lead, a close runner-up is as likely.
        return match, (match.concept, match.runner_up) if match.close else ()

    def similar_labels(self, resolved: ResolvedGoal, labels: list[str]) -> list[str]:
        """For a goal no layer identified with a concept: the ``labels`` (a memory's) the
        embedding finds similar, most similar first; none for an identified goal or
        without the embedding (the exact head-of-label terms stay the first path)."""
        if resolved.via or not resolved.goal or self.concepts is None:
            return []
        try:
            found = self.concepts.similar_labels(resolved.goal, labels)
        except EmbeddingUnavailableError:
            return []
        return sorted(found, key=lambda label: (-found[label], label))

