"""The optional vision endpoint against a local OpenAI-compatible http.server."""

from __future__ import annotations

import base64
import json
import threading
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

import cv2
import numpy as np
import pytest

from oval_ros.detections import Detection
from oval_ros.navigation.verification import VerificationConfig, View, verify
from oval_ros.navigation.vision_endpoint import (
    VisionEndpoint,
    VisionEndpointConfig,
    parse_probability,
)


class FakeChat:
    """A chat-completions server: records requests, answers with ``reply`` or ``status``."""

    def __init__(self) -> None:
        self.requests: list[dict[str, Any]] = []
        self.headers: list[dict[str, str]] = []
        self.reply = "0.83"
        self.status = 200
        fake = self

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self) -> None:
                length = int(self.headers["Content-Length"])
                fake.requests.append({"path": self.path,
                                      "body": json.loads(self.rfile.read(length))})
                fake.headers.append(dict(self.headers))
                out = json.dumps({"choices": [{"message": {"role": "assistant",
                                                           "content": fake.reply}}]})
                self.send_response(fake.status)
                self.send_header("Content-Type", "application/json")
                self.end_headers()
                self.wfile.write(out.encode())

            def log_message(self, *args: object) -> None:
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}/v1"
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self.thread.start()

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()


@pytest.fixture
def chat() -> Iterator[FakeChat]:
    server = FakeChat()
    yield server
    server.close()


def frames(n: int) -> list[np.ndarray]:
    rng = np.random.default_rng(0)
    return [rng.integers(0, 255, (60, 80, 3), dtype=np.uint8) for _ in range(n)]


SEEN = [View((Detection("cup", 0.9, (0, 0, 10, 10)),), 100, 100)]


def test_request_format_and_probability(chat: FakeChat) -> None:
    ep = VisionEndpoint(VisionEndpointConfig(base_url=chat.url, model="vlm", api_key="k"))
    images = frames(3)
    answer = ep.probability(images, "cup", ["mug"])
    assert answer.probability == pytest.approx(0.83) and answer.error == ""
    req = chat.requests[0]
    assert req["path"] == "/v1/chat/completions"
    assert chat.headers[0]["Authorization"] == "Bearer k"
    body = req["body"]
    assert body["model"] == "vlm"
    content = body["messages"][0]["content"]
    assert content[0]["type"] == "text" and "cup" in content[0]["text"]
    assert "mug" in content[0]["text"]
    urls = [c["image_url"]["url"] for c in content[1:]]
    assert len(urls) == 3
    prefix = "data:image/png;base64,"
    assert all(u.startswith(prefix) for u in urls)
    png = np.frombuffer(base64.b64decode(urls[1][len(prefix):]), np.uint8)
    bgr = cv2.imdecode(png, cv2.IMREAD_COLOR)
    assert bgr is not None
    decoded = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    assert np.array_equal(decoded, images[1])  # lossless, RGB order kept


def test_verify_uses_endpoint_phi(chat: FakeChat) -> None:
    cfg = VerificationConfig(use_vision_endpoint=True,
                             endpoint=VisionEndpointConfig(base_url=chat.url, model="vlm"))
    chat.reply = "Probability: 20%"
    result = verify(SEEN, "cup", [], 0.5, cfg, VisionEndpoint(cfg.endpoint), frames(2))
    assert result.source == "endpoint" and result.phi == pytest.approx(0.2)
    assert result.score == pytest.approx(0.35) and not result.passed


@pytest.mark.parametrize("status,reply", [(500, "0.9"), (200, "I cannot tell.")])
def test_failure_falls_back_to_detections(chat: FakeChat, status: int, reply: str) -> None:
    chat.status, chat.reply = status, reply
    cfg = VerificationConfig(use_vision_endpoint=True,
                             endpoint=VisionEndpointConfig(base_url=chat.url, model="vlm"))
    result = verify(SEEN, "cup", [], 0.5, cfg, VisionEndpoint(cfg.endpoint), frames(2))
    assert result.source == "detections" and result.phi == pytest.approx(0.9)
    assert result.note and len(chat.requests) == 1


def test_unreachable_and_unconfigured_endpoints(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("OVAL_VLM_BASE_URL", raising=False)
    monkeypatch.delenv("OVAL_VLM_MODEL", raising=False)
    assert "no endpoint configured" in VisionEndpoint().probability(frames(1), "cup", []).error
    dead = VisionEndpoint(VisionEndpointConfig(base_url="http://127.0.0.1:9", model="m",
                                               timeout=2.0))
    answer = dead.probability(frames(1), "cup", [])
    assert answer.probability is None and "endpoint failed" in answer.error


def test_environment_configures_the_endpoint(chat: FakeChat, monkeypatch: pytest.MonkeyPatch
                                              ) -> None:
    monkeypatch.setenv("OVAL_VLM_BASE_URL", chat.url)
    monkeypatch.setenv("OVAL_VLM_MODEL", "env-model")
    monkeypatch.setenv("OVAL_VLM_API_KEY", "env-key")
    assert VisionEndpoint().probability(frames(1), "cup", []).probability == pytest.approx(0.83)
    assert chat.requests[0]["body"]["model"] == "env-model"
    assert chat.headers[0]["Authorization"] == "Bearer env-key"


@pytest.mark.parametrize("text,value", [
    ("0.7", 0.7), ("about .25", 0.25), ("85%", 0.85), ("I'd say 90", 0.9), ("1", 1.0),
    ("none", None), ("250", None),
])
def test_parse_probability(text: str, value: float | None) -> None:
    got = parse_probability(text)
    assert got == (pytest.approx(value) if value is not None else None)
