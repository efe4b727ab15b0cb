"""Labelled boxes from a detector's reply, parsed tolerantly and checked strictly (no ROS).

Two reply formats (the request side is :mod:`oval_ros.perception.backends`):

- the plain HTTP detection contract: a JSON object ``{"detections": [{"label": str,
  "score": float in [0, 1], "box": [x_min, y_min, x_max, y_max]}]}``, boxes in pixels of
  the image as sent;
- an OpenAI-compatible chat completion whose message content holds the box list grounding
  VLMs such as Qwen2.5-VL answer with: ``[{"bbox_2d": [x1, y1, x2, y2], "label": "cup"}]``,
  often inside a ```json fence, sometimes with prose around it or cut off by the token
  limit, with ``bbox`` / ``box`` / ``box_2d`` for the box key and an optional ``score`` /
  ``confidence``. The coordinate convention is a setting (:data:`BOX_FORMATS`).

A reply that cannot be read at all raises :class:`DetectorReplyError` (one reason per
failure kind). Each unusable box inside a readable reply is left out and counted by reason
(:class:`ParsedReply`): non-finite or non-numeric coordinates, no area once clipped to the
image, a score that is no number in [0, 1], a label that is no non-empty string of at most
:data:`MAX_LABEL_CHARS` characters, and boxes beyond ``max_detections`` (the best-scored
are kept).
"""

from __future__ import annotations

import json
import math
import re
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

from oval_ros.detections import Detection

# Coordinate conventions of a VLM's boxes: pixels of the image as sent, Qwen2-VL's 0..1000
# grid, or fractions of the image.
BOX_FORMATS = ("pixels", "normalized_1000", "normalized_1")
# Longest label kept (characters); a detector's label is a few words.
MAX_LABEL_CHARS = 100
# Largest reply read (bytes): a model that loops or a hostile server cannot exhaust memory,
# and the tolerant scan below stays cheap.
MAX_REPLY_BYTES = 1 << 20
# Longest VLM answer searched for boxes (characters; 100 boxes take about 6000) and most
# JSON decodes tried on one answer: prose full of brackets cannot make the search quadratic.
MAX_ANSWER_CHARS = 1 << 16
MAX_DECODES = 2000

BOX_KEYS = ("bbox_2d", "bbox", "box", "box_2d")
LABEL_KEYS = ("label", "name", "class", "category")
SCORE_KEYS = ("score", "confidence")

# Reasons a box is left out (counted per reply).
BAD_BOX = "bad_box"
NON_FINITE_BOX = "non_finite_box"
EMPTY_BOX = "empty_box"
BAD_SCORE = "bad_score"
BAD_LABEL = "bad_label"
TOO_MANY = "too_many_detections"

_FENCE = re.compile(r"```[A-Za-z0-9_-]*[ \t]*\n?(.*?)```", re.DOTALL)


class DetectorReplyError(Exception):
    """A request that gave no usable reply; ``reason`` is a short key for the drop count."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"{reason}: {detail}")
        self.reason = reason
        self.detail = detail


@dataclass(frozen=True)
class BoxGeometry:
    """How reply coordinates map to the original image: the image as sent (maybe
    downscaled), the original, and the reply's convention (one of :data:`BOX_FORMATS`)."""

    sent_width: int
    sent_height: int
    width: int
    height: int
    box_format: str = "pixels"

    def __post_init__(self) -> None:
        if self.box_format not in BOX_FORMATS:
            raise ValueError(f"box format {self.box_format!r} is not one of {BOX_FORMATS}")
        if min(self.sent_width, self.sent_height, self.width, self.height) <= 0:
            raise ValueError("image sides must be positive")

    def scale(self) -> tuple[float, float]:
        """Factors from reply coordinates to original pixels (x, y)."""
        if self.box_format == "normalized_1000":
            return self.width / 1000.0, self.height / 1000.0
        if self.box_format == "normalized_1":
            return float(self.width), float(self.height)
        return self.width / self.sent_width, self.height / self.sent_height


@dataclass(frozen=True)
class ParsedReply:
    """The boxes kept (original pixels, clipped) and how many were left out, by reason."""

    detections: tuple[Detection, ...]
    refused: Counter[str] = field(default_factory=Counter)


def _number(value: Any) -> float | None:
    """A JSON number as a float (bools and strings are not numbers); None otherwise."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    try:
        return float(value)
    except OverflowError:  # an integer beyond float range
        return math.inf


def _first(item: dict[str, Any], keys: tuple[str, ...]) -> Any:
    return next((item[k] for k in keys if k in item), None)


def _check_box(raw: Any, geometry: BoxGeometry) -> tuple[int, int, int, int] | str:
    """Reply coordinates -> a clipped integer box in original pixels (max exclusive), or the
    reason it is refused."""
    if not isinstance(raw, list | tuple) or len(raw) != 4:
        return BAD_BOX
    values = [_number(v) for v in raw]
    if any(v is None for v in values):
        return BAD_BOX
    x0, y0, x1, y1 = (float(v) for v in values if v is not None)
    sx, sy = geometry.scale()
    x0, x1, y0, y1 = x0 * sx, x1 * sx, y0 * sy, y1 * sy
    if not all(math.isfinite(v) for v in (x0, y0, x1, y1)):
        return NON_FINITE_BOX
    x0, x1 = min(max(x0, 0.0), geometry.width), min(max(x1, 0.0), geometry.width)
    y0, y1 = min(max(y0, 0.0), geometry.height), min(max(y1, 0.0), geometry.height)
    if x1 <= x0 or y1 <= y0:  # inverted, degenerate, or wholly off the image
        return EMPTY_BOX
    return math.floor(x0), math.floor(y0), math.ceil(x1), math.ceil(y1)


def _check_label(raw: Any) -> str | None:
    if not isinstance(raw, str):
        return None
    label = " ".join(raw.split())
    return label if 0 < len(label) <= MAX_LABEL_CHARS else None


def _check_score(raw: Any) -> float | None:
    score = _number(raw)
    return score if score is not None and 0.0 <= score <= 1.0 else None


def check_items(items: list[Any], geometry: BoxGeometry, max_detections: int,
                default_score: float | None = None) -> ParsedReply:
    """Untrusted box objects -> the valid detections and the refusal counts.

    Each item must be a JSON object with a box (any of :data:`BOX_KEYS`), a label (any of
    :data:`LABEL_KEYS`) and a score (:data:`SCORE_KEYS`); ``default_score`` stands in for
    a missing score (VLMs rarely give one), None makes it required.
    """
    refused: Counter[str] = Counter()
    kept: list[Detection] = []
    for item in items:
        if not isinstance(item, dict):
            refused[BAD_BOX] += 1
            continue
        box = _check_box(_first(item, BOX_KEYS), geometry)
        label = _check_label(_first(item, LABEL_KEYS))
        raw_score = _first(item, SCORE_KEYS)
        score = default_score if raw_score is None else _check_score(raw_score)
        if isinstance(box, str):
            refused[box] += 1
        elif label is None:
            refused[BAD_LABEL] += 1
        elif score is None:
            refused[BAD_SCORE] += 1
        else:
            kept.append(Detection(label=label, score=score, box=box))
    if len(kept) > max_detections:
        refused[TOO_MANY] += len(kept) - max_detections
        # Stable sort: among equal scores the model's own order decides.
        kept = sorted(kept, key=lambda d: -d.score)[:max_detections]
    return ParsedReply(tuple(kept), refused)


def _load_json(body: bytes | str) -> Any:
    if len(body) > MAX_REPLY_BYTES:
        raise DetectorReplyError("reply_too_large",
                                 f"{len(body)} bytes, at most {MAX_REPLY_BYTES} are read")
    try:
        return json.loads(body)
    except (ValueError, RecursionError) as err:  # UnicodeDecodeError is a ValueError
        raise DetectorReplyError("not_json", f"{type(err).__name__}: {err}") from None


def parse_http_reply(body: bytes | str, geometry: BoxGeometry,
                     max_detections: int) -> ParsedReply:
    """A reply of the plain HTTP detection contract (module docstring); scores required."""
    reply = _load_json(body)
    if not isinstance(reply, dict) or not isinstance(reply.get("detections"), list):
        raise DetectorReplyError("bad_shape", "expected an object with a 'detections' list")
    return check_items(reply["detections"], geometry, max_detections)


def chat_content(body: bytes | str) -> str:
    """The text of a chat completion's first choice (a string, or text parts joined)."""
    reply = _load_json(body)
    try:
        content = reply["choices"][0]["message"]["content"]
    except (KeyError, IndexError, TypeError):
        raise DetectorReplyError("bad_shape", "no choices[0].message.content") from None
    if isinstance(content, list):  # content parts, as some servers answer
        content = "".join(p.get("text", "") for p in content
                          if isinstance(p, dict) and isinstance(p.get("text", ""), str))
    if not isinstance(content, str):
        raise DetectorReplyError("bad_shape", "the message content is not text")
    return content


def _box_list(value: Any) -> list[Any] | None:
    """The box objects a decoded JSON value holds: a list (empty = nothing seen, or one
    holding at least one object) or an object wrapping such a list. A lone box object is
    left to the scan, which also finds the ones after it."""
    if isinstance(value, list):
        return value if not value or any(isinstance(v, dict) for v in value) else None
    if isinstance(value, dict) and not any(k in value for k in BOX_KEYS):
        for inner in value.values():
            if isinstance(inner, list) and inner and all(isinstance(v, dict) for v in inner):
                return inner
    return None


def _decode_at(text: str, start: int) -> tuple[Any, int] | None:
    try:
        return json.JSONDecoder().raw_decode(text, start)
    except (ValueError, RecursionError):
        return None


def _scan_objects(text: str, budget: Iterator[int]) -> Iterator[dict[str, Any]]:
    """Every JSON object with a box key found left to right: what survives of a list the
    token limit cut off, or objects written one per line."""
    pos = text.find("{")
    while pos >= 0 and next(budget, None) is not None:
        decoded = _decode_at(text, pos)
        if decoded is not None and isinstance(decoded[0], dict) and \
                any(k in decoded[0] for k in BOX_KEYS):
            yield decoded[0]
            pos = text.find("{", decoded[1])
        else:
            pos = text.find("{", pos + 1)


def content_items(text: str) -> list[Any]:
    """The box objects in a VLM's answer: the first fenced block or the whole text that is
    JSON holding boxes, else the first JSON value found in the prose that does, else every
    box object found by scanning; a text with none raises DetectorReplyError."""
    if len(text) > MAX_ANSWER_CHARS:
        raise DetectorReplyError("answer_too_long",
                                 f"{len(text)} characters, at most {MAX_ANSWER_CHARS}")
    budget = iter(range(MAX_DECODES))
    for block in [*_FENCE.findall(text), text]:
        block = block.strip()
        decoded = _decode_at(block, 0)
        if decoded is not None and (found := _box_list(decoded[0])) is not None:
            return found
    for m in re.finditer(r"[\[{]", text):
        if next(budget, None) is None:
            break
        decoded = _decode_at(text, m.start())
        if decoded is not None and (found := _box_list(decoded[0])) is not None:
            return found
    scanned = list(_scan_objects(text, budget))
    if scanned:
        return scanned
    raise DetectorReplyError("no_boxes", f"no JSON box list in the answer {text[:80]!r}")


def parse_vlm_reply(body: bytes | str, geometry: BoxGeometry, max_detections: int,
                    default_score: float) -> ParsedReply:
    """A chat completion holding a grounding VLM's box list (module docstring)."""
    return check_items(content_items(chat_content(body)), geometry, max_detections,
                       default_score)
