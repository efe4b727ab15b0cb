"""Layered goal synonyms: lexicon, optional WordNet, optional chat endpoint (no ROS)."""

from __future__ import annotations

import gzip
import json
import threading
import time
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

import pytest

from oval_ros.goals.synonyms import (
    DEFAULT_WORDNET,
    ChatEndpointLayer,
    LexiconLayer,
    SynonymProvider,
    WordNetLayer,
    parse_synonym_reply,
)

CATEGORIES = [
    "toilet", "sink", "shower", "towel", "bathtub", "mirror", "fridge", "oven", "microwave",
    "kettle", "cup", "cabinet", "bed", "nightstand", "lamp", "wardrobe", "pillow", "sofa",
    "tv", "coffee table", "remote control", "armchair", "potted plant", "bookshelf", "book",
    "desk", "chair", "monitor", "laptop", "dining table", "vase", "trash can", "bench",
]


def test_lexicon_covers_the_household_categories() -> None:
    lexicon = LexiconLayer()
    missing = [c for c in CATEGORIES if not lexicon.knows(c)]
    assert missing == []
    assert all(lexicon.synonyms(c) for c in CATEGORIES)


def test_lexicon_groups_are_symmetric_and_careful() -> None:
    lexicon = LexiconLayer()
    assert "sofa" in lexicon.synonyms("couch")
    assert "couch" in lexicon.synonyms("sofa")
    assert "television" in lexicon.synonyms("tv")
    assert "monitor" not in lexicon.synonyms("tv")
    assert "tv" not in lexicon.synonyms("monitor")
    assert "cupboard" not in lexicon.synonyms("cup")
    assert lexicon.synonyms("spaceship") == []


def test_lexicon_refuses_a_term_in_two_groups(tmp_path: Path) -> None:
    path = tmp_path / "lex.yaml"
    path.write_text("sofa: [couch]\nbench: [Couches]\n")
    with pytest.raises(ValueError, match="'couch' is in two groups"):
        LexiconLayer(path)


def test_provider_lexicon_only() -> None:
    result = SynonymProvider().expand("Couches")
    assert result.goal == "couch"
    assert result.synonyms[0] == "sofa" and "couch" not in result.synonyms
    assert result.layers == ("lexicon",)
    unknown = SynonymProvider().expand("spaceship")
    assert (unknown.synonyms, unknown.layers) == ((), ())
    assert unknown.skipped == {"lexicon": "goal not in lexicon"}


def test_wordnet_unavailable_is_skipped_with_reason(tmp_path: Path) -> None:
    provider = SynonymProvider(extra_layers=[WordNetLayer(tmp_path / "absent.json.gz")])
    result = provider.expand("dishwasher")
    assert result.layers == ()
    assert result.skipped["wordnet"].startswith("WordNet data")
    assert "FileNotFoundError" in result.skipped["wordnet"]
    corrupt = tmp_path / "corrupt.json.gz"
    corrupt.write_bytes(gzip.compress(b'{"senses": {}}'))
    assert not WordNetLayer(corrupt).available()


def test_wordnet_layer_on_the_packaged_data() -> None:
    layer = WordNetLayer()
    assert layer.path == DEFAULT_WORDNET and layer.available()
    provider = SynonymProvider(extra_layers=[layer])
    result = provider.expand("dishwasher")
    assert result.layers == ("wordnet",)
    assert "dishwashing machine" in result.synonyms
    # A goal the lexicon knows never reaches WordNet (first senses: "monitor" = a proctor).
    known = provider.expand("monitor")
    assert known.layers == ("lexicon",) and "proctor" not in known.synonyms
    assert known.skipped["wordnet"] == "lexicon answered"
    # Senses in WordNet's order with their tag counts; a plural falls back to its base.
    plant = layer.senses("plants")
    assert plant == layer.senses("plant") and len(plant) == 4
    assert "flora" in layer.lemmas(plant[1].synset) and plant[0].tag_count > 0
    assert "works" in layer.synonyms("plant")  # first sense: a factory
    # Hypernyms nearest first, within the depth limit.
    assert layer.hypernyms("paperback", 1) == ["book", "volume"]
    deeper = layer.hypernyms("paperback", 3)
    assert deeper[:2] == ["book", "volume"] and "creation" in deeper
    assert "artifact" not in deeper and "artifact" in layer.hypernyms("paperback", 4)
    # A genus means its kinds: "ficus" reaches the plants through its members.
    assert "plant" in layer.hypernyms("ficus", 4)
    assert layer.hypernyms("spaceshipz", 4) == [] and layer.synonyms("spaceshipz") == []
    # Any part of speech, inflected or not, is an English word.
    assert all(layer.knows(w) for w in ("running", "quickly", "mice", "tallest", "went"))
    assert not any(layer.knows(w) for w in ("toliet", "zyxw", "cabnet"))
    # The file is parsed once per process.
    assert WordNetLayer()._data() is layer._data()


class ChatHandler(BaseHTTPRequestHandler):
    """Speaks the OpenAI chat-completions format; behaviour set on the server object."""

    def do_POST(self) -> None:
        server: Any = self.server
        length = int(self.headers["Content-Length"])
        server.requests.append({
            "path": self.path,
            "auth": self.headers.get("Authorization"),
            "body": json.loads(self.rfile.read(length)),
        })
        if server.delay:
            time.sleep(server.delay)
        if server.status != 200:
            self.send_error(server.status, "boom")
            return
        reply = {"id": "x", "object": "chat.completion", "model": "m", "choices": [
            {"index": 0, "finish_reason": "stop",
             "message": {"role": "assistant", "content": server.content}}]}
        data = json.dumps(reply).encode()
        self.send_response(200)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(data)))
        self.end_headers()
        self.wfile.write(data)

    def log_message(self, format: str, *args: Any) -> None:
        return


@pytest.fixture
def chat_server() -> Iterator[Any]:
    server: Any = ThreadingHTTPServer(("127.0.0.1", 0), ChatHandler)
    server.daemon_threads = True
    server.requests, server.delay, server.status = [], 0.0, 200
    server.content = '["davenport", "Chesterfields", "sofa"]'
    thread = threading.Thread(target=server.serve_forever, args=(0.05,), daemon=True)
    thread.start()
    server.url = f"http://127.0.0.1:{server.server_address[1]}/v1"
    yield server
    server.shutdown()
    server.server_close()


def test_chat_endpoint_request_and_reply(chat_server: Any) -> None:
    layer = ChatEndpointLayer(chat_server.url, "tiny-model", "sekret", timeout=5.0)
    result = SynonymProvider(extra_layers=[layer]).expand("couch")
    assert result.layers == ("lexicon", "llm")
    assert result.synonyms[-2:] == ("davenport", "chesterfield")  # sofa: already there
    [req] = chat_server.requests
    assert req["path"] == "/v1/chat/completions"
    assert req["auth"] == "Bearer sekret"
    assert req["body"]["model"] == "tiny-model"
    assert req["body"]["messages"][-1]["role"] == "user"
    assert "'couch'" in req["body"]["messages"][-1]["content"]


def test_chat_endpoint_from_environment_with_comma_reply(
    chat_server: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("OVAL_LLM_BASE_URL", chat_server.url)
    monkeypatch.setenv("OVAL_LLM_MODEL", "env-model")
    monkeypatch.delenv("OVAL_LLM_API_KEY", raising=False)
    chat_server.content = "dishwashing machine, dish washer"
    result = SynonymProvider(extra_layers=[ChatEndpointLayer()]).expand("dishwasher")
    assert result.layers == ("llm",)
    assert result.synonyms == ("dishwashing machine", "dish washer")
    assert chat_server.requests[0]["body"]["model"] == "env-model"
    assert chat_server.requests[0]["auth"] is None


def test_chat_endpoint_error_falls_back(chat_server: Any) -> None:
    chat_server.status = 500
    layer = ChatEndpointLayer(chat_server.url, "m", timeout=5.0)
    result = SynonymProvider(extra_layers=[layer]).expand("sofa")
    assert result.layers == ("lexicon",)
    assert "couch" in result.synonyms
    assert "HTTPError" in result.skipped["llm"] and "500" in result.skipped["llm"]


def test_chat_endpoint_timeout_falls_back(chat_server: Any) -> None:
    chat_server.delay = 1.0
    layer = ChatEndpointLayer(chat_server.url, "m", timeout=0.2)
    result = SynonymProvider(extra_layers=[layer]).expand("sofa")
    assert result.layers == ("lexicon",)
    assert "timed out" in result.skipped["llm"]


def test_chat_endpoint_unconfigured_and_garbage(chat_server: Any,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("OVAL_LLM_BASE_URL", raising=False)
    monkeypatch.delenv("OVAL_LLM_MODEL", raising=False)
    result = SynonymProvider(extra_layers=[ChatEndpointLayer()]).expand("sofa")
    assert result.skipped["llm"].startswith("no endpoint configured")
    chat_server.content = None  # a reply without text
    result = SynonymProvider(extra_layers=[ChatEndpointLayer(chat_server.url, "m")]).expand("x")
    assert result.skipped["llm"] == "endpoint reply has no text content"


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        ('["a", "b c"]', ["a", "b c"]),
        ('```json\n["a", "b"]\n```', ["a", "b"]),
        ("a, b ,c", ["a", "b", "c"]),
        ("- a\n- b\n", ["a", "b"]),
        ('"a", "b"', ["a", "b"]),
    ],
)
def test_parse_synonym_reply(content: str, expected: list[str]) -> None:
    assert parse_synonym_reply(content) == expected
