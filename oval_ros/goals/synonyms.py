"""Goal synonyms Ḡ_t for the memory query, from layered sources (paper §III-C.1).

The paper asks an LLM (GPT-4o-mini) once per episode. Here the layers are, in order:

1. :class:`LexiconLayer`, the curated household lexicon ``oval_ros/data/lexicon.yaml``;
2. :class:`WordNetLayer`, optional: WordNet 3.0 read through ``nltk`` from Debian's
   ``wordnet-base`` files, asked only when the lexicon does not know the goal (WordNet's
   first sense of household words is often wrong: "monitor" is a person first);
3. :class:`ChatEndpointLayer`, optional: an OpenAI-compatible chat endpoint.

Every layer that answers adds its terms (normalised like labels, de-duplicated, goal
excluded); one that is disabled, unavailable, failing or has no synonyms for the goal is
skipped with its reason, so the lower layers' answer stands. :class:`SynonymResult` says
which layers answered.

WordNet set-up (what a machine must do once, see :func:`prepare_wordnet_data`):
``apt-get install -y wordnet-base wordnet-sense-index`` (nltk needs ``index.sense``),
``pip install nltk``, then copy (not symlink: nltk rejects symlinked data) the plain files
of ``/usr/share/wordnet`` into
``$NLTK_DATA/corpora/wordnet`` and write the ``lexnames`` file Debian lacks.
"""

from __future__ import annotations

import functools
import json
import os
import re
import shutil
import urllib.error
import urllib.request
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import yaml

from oval_ros.goals.labels import DATA_DIR, normalise_label

DEFAULT_LEXICON = DATA_DIR / "lexicon.yaml"
DEBIAN_WORDNET = Path("/usr/share/wordnet")

# WordNet 3.0's lexicographer files (lexnames(5WN)); Debian's wordnet-base omits the file.
_LEXNAMES = (
    "adj.all adj.pert adv.all noun.Tops noun.act noun.animal noun.artifact "
    "noun.attribute noun.body noun.cognition noun.communication noun.event noun.feeling "
    "noun.food noun.group noun.location noun.motive noun.object noun.person "
    "noun.phenomenon noun.plant noun.possession noun.process noun.quantity noun.relation "
    "noun.shape noun.state noun.substance noun.time verb.body verb.change verb.cognition "
    "verb.communication verb.competition verb.consumption verb.contact verb.creation "
    "verb.emotion verb.motion verb.perception verb.possession verb.social verb.stative "
    "verb.weather adj.ppl"
).split()
_SYNTACTIC_CATEGORY = {"adj": 3, "adv": 4, "noun": 1, "verb": 2}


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


def prepare_wordnet_data(nltk_data: Path, source: Path = DEBIAN_WORDNET) -> Path:
    """Copy Debian's WordNet files to ``nltk_data/corpora/wordnet`` and add ``lexnames``."""
    if not (source / "data.noun").is_file():
        raise FileNotFoundError(f"no WordNet in {source} (apt-get install wordnet-base)")
    if not (source / "index.sense").is_file():
        raise FileNotFoundError(f"no {source}/index.sense (apt-get install wordnet-sense-index)")
    target = nltk_data / "corpora" / "wordnet"
    target.mkdir(parents=True, exist_ok=True)
    for f in source.iterdir():
        if f.is_file():
            shutil.copyfile(f, target / f.name)
    lines = [f"{i:02d}\t{n}\t{_SYNTACTIC_CATEGORY[n.split('.')[0]]}"
             for i, n in enumerate(_LEXNAMES)]
    (target / "lexnames").write_text("\n".join(lines) + "\n")
    return target


class WordNetLayer:
    """Lemmas of the goal's first noun sense in WordNet (nltk over a prepared directory).

    ``wordnet_dir`` (``<root>/corpora/wordnet``) defaults to ``$NLTK_DATA/corpora/wordnet``;
    ``<root>`` is added to ``nltk.data.path``, outside which nltk refuses to read.
    """

    name = "wordnet"

    def __init__(self, wordnet_dir: Path | None = None, max_terms: int = 8) -> None:
        if wordnet_dir is None and os.environ.get("NLTK_DATA"):
            wordnet_dir = Path(os.environ["NLTK_DATA"]) / "corpora" / "wordnet"
        self.wordnet_dir = wordnet_dir
        self.max_terms = max_terms
        self._reader: Any = None

    def _load(self) -> Any:
        if self._reader is None:
            if self.wordnet_dir is None or not (self.wordnet_dir / "lexnames").is_file():
                raise LayerUnavailableError(f"no prepared WordNet directory ({self.wordnet_dir})")
            self._reader = _wordnet_reader(self.wordnet_dir.resolve())
        return self._reader

    def available(self) -> bool:
        """Whether the prepared data is there and readable (loads it)."""
        try:
            self._load()
        except LayerUnavailableError:
            return False
        return True

    def knows(self, word: str) -> bool:
        """Whether WordNet has the word in any part of speech (a real English word)."""
        return bool(self._load().synsets(word.replace(" ", "_")))

    def synonyms(self, goal: str) -> list[str]:
        """Lemma names of the first noun synset of the goal (underscores → spaces)."""
        synsets = self._load().synsets(goal.replace(" ", "_"), pos="n")
        if not synsets:
            return []
        names = [n.replace("_", " ") for n in synsets[0].lemma_names()]
        return names[: self.max_terms]


@functools.cache
def _wordnet_reader(directory: Path) -> Any:
    """One reader per prepared directory and process: building it parses the whole
    database (seconds), and a benchmark builds a layer for every episode."""
    try:
        import nltk
        from nltk.corpus.reader.wordnet import WordNetCorpusReader
    except ImportError as exc:
        raise LayerUnavailableError(f"nltk not importable: {exc}") from exc
    # nltk only reads corpora under a root on its data path (NLTK_DATA included).
    root = str(directory.parent.parent)
    if root not in nltk.data.path:
        nltk.data.path.append(root)
    with warnings.catch_warnings():  # "multilingual functions are not available"
        warnings.simplefilter("ignore", UserWarning)
        return WordNetCorpusReader(str(directory), None)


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
