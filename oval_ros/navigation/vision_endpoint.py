"""Optional φ backend: an OpenAI-compatible vision chat endpoint (the paper uses GPT-4o).

POST ``{base_url}/chat/completions`` with one user message holding the question and the
K views as ``data:image/png;base64,…`` URLs; the reply's first number is read as the
probability (a percentage such as "85%" or a number above 1 is divided by 100). Base URL,
model and key come from the config or the environment (OVAL_VLM_BASE_URL, OVAL_VLM_MODEL,
OVAL_VLM_API_KEY). Any failure — not configured, network, HTTP, timeout, malformed reply,
no number — gives ``probability=None`` and the reason, and the caller falls back to the
detector's evidence. urllib only, no extra dependency.
"""

from __future__ import annotations

import base64
import json
import os
import re
import urllib.error
import urllib.request
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

_NUMBER = re.compile(r"(\d+(?:\.\d+)?|\.\d+)\s*(%?)")

QUESTION = (
    "These {k} images were taken by a robot turning 360 degrees in place. What is the "
    "probability that a {goal}{also} is visible in them? Reply with one number between 0 "
    "and 1 only."
)


@dataclass(frozen=True)
class VisionEndpointConfig:
    """Endpoint settings; empty strings mean "read the environment variable"."""

    base_url: str = ""
    model: str = ""
    api_key: str = ""
    timeout: float = 30.0
    max_images: int = 12
    # Longer image side sent (px); views are shrunk with area interpolation beyond it.
    max_side: int = 512


@dataclass(frozen=True)
class EndpointAnswer:
    """The probability, or None and the reason for the fallback."""

    probability: float | None
    error: str = ""


def png_data_url(rgb: NDArray[np.uint8], max_side: int) -> str:
    """An RGB image as a ``data:image/png;base64,…`` URL, shrunk to ``max_side``."""
    h, w = rgb.shape[:2]
    scale = max_side / max(h, w)
    image = rgb
    if scale < 1.0:
        image = np.asarray(cv2.resize(rgb, (max(1, round(w * scale)), max(1, round(h * scale))),
                                      interpolation=cv2.INTER_AREA), dtype=np.uint8)
    ok, buf = cv2.imencode(".png", cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    if not ok:
        raise ValueError("PNG encoding failed")
    return "data:image/png;base64," + base64.b64encode(buf.tobytes()).decode("ascii")


def parse_probability(text: str) -> float | None:
    """The first number in a reply as a probability in [0, 1]; None when there is none."""
    m = _NUMBER.search(text)
    if m is None:
        return None
    value = float(m.group(1))
    if m.group(2) == "%" or value > 1.0:
        value /= 100.0
    return value if 0.0 <= value <= 1.0 else None


class VisionEndpoint:
    """Asks an OpenAI-compatible endpoint for φ over a set of views."""

    def __init__(self, config: VisionEndpointConfig | None = None) -> None:
        cfg = config or VisionEndpointConfig()
        self.config = cfg
        self.base_url = cfg.base_url or os.environ.get("OVAL_VLM_BASE_URL", "")
        self.model = cfg.model or os.environ.get("OVAL_VLM_MODEL", "")
        self.api_key = cfg.api_key or os.environ.get("OVAL_VLM_API_KEY", "")

    def request_body(self, images: Sequence[NDArray[np.uint8]], goal: str,
                     synonyms: Sequence[str]) -> dict[str, object]:
        """The chat-completions request for these views."""
        also = f" (also called {', '.join(synonyms)})" if synonyms else ""
        views = list(images)[: self.config.max_images]
        content: list[dict[str, object]] = [{
            "type": "text", "text": QUESTION.format(k=len(views), goal=goal, also=also),
        }]
        for img in views:
            content.append({"type": "image_url",
                            "image_url": {"url": png_data_url(img, self.config.max_side)}})
        return {"model": self.model, "temperature": 0,
                "messages": [{"role": "user", "content": content}]}

    def probability(self, images: Sequence[NDArray[np.uint8]], goal: str,
                    synonyms: Sequence[str]) -> EndpointAnswer:
        """φ from the endpoint, or None with the reason."""
        if not self.base_url or not self.model:
            return EndpointAnswer(None, "no endpoint configured (OVAL_VLM_BASE_URL, "
                                        "OVAL_VLM_MODEL)")
        if not images:
            return EndpointAnswer(None, "no images to send")
        headers = {"Content-Type": "application/json"}
        if self.api_key:
            headers["Authorization"] = f"Bearer {self.api_key}"
        try:
            body = json.dumps(self.request_body(images, goal, synonyms)).encode()
            request = urllib.request.Request(
                self.base_url.rstrip("/") + "/chat/completions", data=body, headers=headers,
                method="POST")
            with urllib.request.urlopen(request, timeout=self.config.timeout) as response:
                reply = json.loads(response.read().decode())
            content = reply["choices"][0]["message"]["content"]
        except (urllib.error.URLError, TimeoutError, OSError, ValueError, KeyError,
                IndexError, TypeError) as exc:
            return EndpointAnswer(None, f"endpoint failed: {type(exc).__name__}: {exc}")
        if not isinstance(content, str):
            return EndpointAnswer(None, "endpoint reply has no text content")
        value = parse_probability(content)
        if value is None:
            return EndpointAnswer(None, f"no probability in reply {content[:80]!r}")
        return EndpointAnswer(value)
