"""Goal synonyms Ḡ_t for the memory query, from layered sources (paper §III-C.1).

The paper asks an LLM (GPT-4o-mini) once per episode. Here the layers are, in order:

1. :class:`LexiconLayer`, the curated household lexicon ``oval_ros/data/lexicon.yaml``;
2. :class:`WordNetLayer`: WordNet 3.0's nouns, packaged with oval_ros (so on every
   install), asked only when the lexicon does not know the goal (WordNet's first sense of
   household words is often wrong: "monitor" is a person first);
3. :class:`ChatEndpointLayer`, optional: an OpenAI-compatible chat endpoint.

Every layer that answers adds its terms (normalised like labels, de-duplicated, goal
excluded); one that is disabled, unavailable, failing or has no synonyms for the goal is
skipped with its reason, so the lower layers' answer stands. :class:`SynonymResult` says
which layers answered.
"""

from __future__ import annotations

import functools
import gzip
import json
import os
import re
import urllib.error
import urllib.request
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import yaml

from oval_ros.goals.labels import DATA_DIR, normalise_label

DEFAULT_LEXICON = DATA_DIR / "lexicon.yaml"
DEFAULT_WORDNET = DATA_DIR / "wordnet_nouns.json.gz"


class LayerUnavailableError(Exception):
    """A layer cannot answer; the message is the reason reported in SynonymResult."""


class SynonymLayer(Protocol):
    """One source of synonyms."""

    name: str

    def synonyms(self, goal: str) -> list[str]:
        """Synonyms of a normalised goal; raises LayerUnavailableError when it cannot answer."""
        ...


@dataclass(frozen=True)
class SynonymResult:
    """Normalised goal, its synonyms, the layers that answered and the skipped ones;
    ``sources``: synonym -> the layer that supplied it first."""

    goal: str
    synonyms: tuple[str, ...]
    layers: tuple[str, ...]
    skipped: dict[str, str] = field(default_factory=dict)
    sources: dict[str, str] = field(default_factory=dict)


class LexiconLayer:
    """The curated lexicon: groups of interchangeable household terms."""

    name = "lexicon"

    def __init__(self, path: Path = DEFAULT_LEXICON) -> None:
        raw = yaml.safe_load(path.read_text(encoding="utf-8"))
        if not isinstance(raw, dict):
            raise ValueError(f"{path}: expected a mapping of term → list of synonyms")
        self.groups: list[tuple[str, ...]] = []
        self._group_of: dict[str, int] = {}
        for canonical, syns in raw.items():
            terms: list[str] = []
            for term in [str(canonical), *(str(s) for s in syns or [])]:
                norm = normalise_label(term)
                if norm in terms:
                    continue
                if norm in self._group_of:
                    raise ValueError(f"{path}: '{norm}' is in two groups")
                self._group_of[norm] = len(self.groups)
                terms.append(norm)
            self.groups.append(tuple(terms))

    def knows(self, goal: str) -> bool:
        """Whether the normalised goal is in some group."""
        return goal in self._group_of

    def group(self, goal: str) -> tuple[str, ...]:
        """The goal's whole group, canonical term first (empty when not listed)."""
        index = self._group_of.get(goal)
        return () if index is None else self.groups[index]

    def synonyms(self, goal: str) -> list[str]:
        """The other terms of the goal's group (empty when the goal is not listed)."""
        index = self._group_of.get(goal)
        return [] if index is None else [t for t in self.groups[index] if t != goal]


@dataclass(frozen=True)
class Sense:
    """One noun sense of a word: its synset and how often the sense was tagged in
    WordNet's semantic concordances (0 where never)."""

    synset: int
    tag_count: int


@dataclass(frozen=True)
class _WordNetData:
    senses: dict[str, tuple[Sense, ...]]
    synsets: list[tuple[str, ...]]
    hypernyms: list[tuple[int, ...]]
    members: dict[int, tuple[int, ...]]
    other_words: dict[str, frozenset[str]]  # part of speech -> its lemmas
    exceptions: frozenset[str]


# WordNet's detachment rules (morphy(7WN)): inflected ending -> base ending, per part of speech.
_DETACH: dict[str, tuple[tuple[str, str], ...]] = {
    "noun": (("s", ""), ("ses", "s"), ("xes", "x"), ("zes", "z"), ("ches", "ch"),
             ("shes", "sh"), ("men", "man"), ("ies", "y")),
    "verbs": (("s", ""), ("ies", "y"), ("es", "e"), ("es", ""), ("ed", "e"), ("ed", ""),
              ("ing", "e"), ("ing", "")),
    "adjectives": (("er", ""), ("est", ""), ("er", "e"), ("est", "e")),
    "adverbs": (),
}


@functools.cache
def _load_wordnet(path: Path) -> _WordNetData:
    """One parse per file and process: reading it takes half a second, and a benchmark
    builds a layer for every episode."""
    try:
        raw = json.loads(gzip.decompress(path.read_bytes()))
        return _WordNetData(
            senses={w: tuple(Sense(s, c) for s, c in ss) for w, ss in raw["senses"].items()},
            synsets=[tuple(lemmas) for lemmas in raw["synsets"]],
            hypernyms=[tuple(h) for h in raw["hypernyms"]],
            members={int(k): tuple(v) for k, v in raw["members"].items()},
            other_words={pos: frozenset(raw[pos]) for pos in ("verbs", "adjectives",
                                                             "adverbs")},
            exceptions=frozenset(raw["exceptions"]),
        )
    except (OSError, EOFError, ValueError, KeyError, TypeError) as exc:
        raise LayerUnavailableError(f"WordNet data {path} unreadable: "
                                    f"{type(exc).__name__}: {exc}") from exc


class WordNetLayer:
    """WordNet 3.0 nouns from the packaged ``oval_ros/data/wordnet_nouns.json.gz`` (built
    by ``scripts/build_wordnet_data.py``; licence in ``oval_ros/data/WORDNET_LICENSE``).

    Answers a goal's synonyms (the lemmas of its first noun sense), its hypernyms, and
    whether a word is English at all; the file is read on first use, once per process.
    """

    name = "wordnet"

    def __init__(self, path: Path | None = None, max_terms: int = 8) -> None:
        self.path = path or DEFAULT_WORDNET
        self.max_terms = max_terms

    def _data(self) -> _WordNetData:
        return _load_wordnet(self.path.resolve())

    def available(self) -> bool:
        """Whether the data file is there and readable (loads it)."""
        try:
            self._data()
        except LayerUnavailableError:
            return False
        return True

    def knows(self, word: str) -> bool:
        """Whether WordNet has the word in any part of speech, inflected or not."""
        data = self._data()
        if word in data.senses or word in data.exceptions:
            return True
        if any(word in words for words in data.other_words.values()):
            return True
        return any(word.endswith(end) and word[: len(word) - len(end)] + base in
                   (data.senses if pos == "noun" else data.other_words[pos])
                   for pos, rules in _DETACH.items() for end, base in rules)

    def senses(self, word: str) -> tuple[Sense, ...]:
        """The word's noun senses in WordNet's order (most frequent first); a plural
        falls back to its base form by the detachment rules."""
        data = self._data()
        if word in data.senses:
            return data.senses[word]
        for end, base in _DETACH["noun"]:
            if word.endswith(end) and word[: len(word) - len(end)] + base in data.senses:
                return data.senses[word[: len(word) - len(end)] + base]
        return ()

    def lemmas(self, synset: int) -> tuple[str, ...]:
        """A synset's lemma names (underscores as spaces, WordNet's case)."""
        return self._data().synsets[synset]

    def levels(self, synset: int, depth: int) -> list[tuple[int, ...]]:
        """The synset and its hypernym closure by distance: level 0 is the synset (with a
        plant or animal taxon's members: "a ficus" is one of its kinds), level k the
        synsets k hypernym links above, each at its nearest level, up to ``depth``."""
        data = self._data()
        level = (synset, *data.members.get(synset, ()))
        seen = set(level)
        out = [level]
        for _ in range(depth):
            level = tuple(h for s in level for h in data.hypernyms[s] if h not in seen)
            if not level:
                break
            seen.update(level)
            out.append(tuple(dict.fromkeys(level)))
        return out

    def synonyms(self, goal: str) -> list[str]:
        """Lemma names of the first noun synset of the goal."""
        senses = self.senses(goal)
        return list(self.lemmas(senses[0].synset)[: self.max_terms]) if senses else []

    def hypernyms(self, goal: str, depth: int) -> list[str]:
        """Lemma names of the first noun sense's hypernyms up to ``depth`` links above it,
        nearest first, each once."""
        senses = self.senses(goal)
        if not senses:
            return []
        levels = self.levels(senses[0].synset, depth)[1:]
        return list(dict.fromkeys(n for level in levels for s in level for n in self.lemmas(s)))


_PROMPT = (
    "List common synonyms or alternative names that an image labeller might use for the "
    "household object '{goal}'. Answer with a JSON list of short lowercase strings only."
)


def parse_synonym_reply(content: str) -> list[str]:
    """A JSON list of strings (code fences allowed), else a comma/newline separated list."""
    text = re.sub(r"^```[a-z]*\s*|\s*```$", "", content.strip())
    try:
        parsed = json.loads(text)
    except json.JSONDecodeError:
        parsed = None
    if isinstance(parsed, list):
        return [str(s) for s in parsed if isinstance(s, (str, int, float))]
    return [p.strip(" \"'-*") for p in re.split(r"[,\n]", text) if p.strip(" \"'-*")]


class ChatEndpointLayer:
    """Synonyms from an OpenAI-compatible chat endpoint (POST {base}/chat/completions).

    ``base_url``, ``model`` and ``api_key`` default to the environment variables
    OVAL_LLM_BASE_URL, OVAL_LLM_MODEL and OVAL_LLM_API_KEY; without a base URL and model
    the layer is unavailable. Uses urllib only.
    """

    name = "llm"

    def __init__(
        self,
        base_url: str | None = None,
        model: str | None = None,
        api_key: str | None = None,
        timeout: float = 10.0,
    ) -> None:
        self.base_url = base_url or os.environ.get("OVAL_LLM_BASE_URL")
        self.model = model or os.environ.get("OVAL_LLM_MODEL")
        self.api_key = api_key or os.environ.get("OVAL_LLM_API_KEY")
        self.timeout = timeout

    def synonyms(self, goal: str) -> list[str]:
        """Ask the endpoint once; any failure → LayerUnavailableError with the reason."""
        if not self.base_url or not self.model:
            raise LayerUnavailableError(
                "no endpoint configured (OVAL_LLM_BASE_URL, OVAL_LLM_MODEL)"
            )
        body = {
            "model": self.model,
            "messages": [
                {"role": "system", "content": "You name household objects. Reply in JSON."},
                {"role": "user", "content": _PROMPT.format(goal=goal)},
            ],
            "temperature": 0,
        }
        headers = {"Content-Type": "application/json"}
        if self.api_key:
            headers["Authorization"] = f"Bearer {self.api_key}"
        request = urllib.request.Request(
            self.base_url.rstrip("/") + "/chat/completions",
            data=json.dumps(body).encode(), headers=headers, method="POST",
        )
        try:
            with urllib.request.urlopen(request, timeout=self.timeout) as response:
                reply = json.loads(response.read().decode())
            content = reply["choices"][0]["message"]["content"]
        except (urllib.error.URLError, TimeoutError, OSError, ValueError, KeyError,
                IndexError, TypeError) as exc:
            raise LayerUnavailableError(f"endpoint failed: {type(exc).__name__}: {exc}") from exc
        if not isinstance(content, str):
            raise LayerUnavailableError("endpoint reply has no text content")
        return parse_synonym_reply(content)


class SynonymProvider:
    """Runs the layers in order and merges their answers (see the module docstring)."""

    def __init__(
        self,
        lexicon: LexiconLayer | None = None,
        extra_layers: Sequence[SynonymLayer] = (),
        wordnet_only_if_unknown: bool = True,
    ) -> None:
        self.lexicon = lexicon or LexiconLayer()
        self.extra_layers = list(extra_layers)
        self.wordnet_only_if_unknown = wordnet_only_if_unknown

    def expand(self, goal: str) -> SynonymResult:
        """Normalised goal and the union of the layers' synonyms, in layer order."""
        norm = normalise_label(goal)
        found: list[str] = []
        answered: list[str] = []
        skipped: dict[str, str] = {}
        sources: dict[str, str] = {}

        def take(terms: list[str], layer: str) -> None:
            for t in (normalise_label(s) for s in terms):
                if t and t != norm and t not in found:
                    found.append(t)
                    sources[t] = layer

        if self.lexicon.knows(norm):
            take(self.lexicon.synonyms(norm), self.lexicon.name)
            answered.append(self.lexicon.name)
        else:
            skipped[self.lexicon.name] = "goal not in lexicon"
        for layer in self.extra_layers:
            lexicon_knew = self.lexicon.name in answered
            if layer.name == "wordnet" and self.wordnet_only_if_unknown and lexicon_knew:
                skipped[layer.name] = "lexicon answered"
                continue
            try:
                terms = layer.synonyms(norm)
            except LayerUnavailableError as exc:
                skipped[layer.name] = str(exc)
                continue
            if not terms:  # an empty answer knows nothing of the goal
                skipped[layer.name] = "no synonyms for the goal"
                continue
            take(terms, layer.name)
            answered.append(layer.name)
        return SynonymResult(norm, tuple(found), tuple(answered), skipped, sources)
