"""Unit: the detector's replies parsed (both backends), scaled, clipped and refused."""

from __future__ import annotations

import base64
import io
import json
import urllib.error
import urllib.request
from typing import Any

import cv2
import numpy as np
import pytest

from oval_ros.perception.backends import Detector, DetectorConfig, encode_image
from oval_ros.perception.boxes import (
    BAD_BOX,
    BAD_LABEL,
    BAD_SCORE,
    EMPTY_BOX,
    MAX_ANSWER_CHARS,
    MAX_LABEL_CHARS,
    MAX_REPLY_BYTES,
    NON_FINITE_BOX,
    TOO_MANY,
    BoxGeometry,
    DetectorReplyError,
    content_items,
    parse_http_reply,
    parse_vlm_reply,
)
from oval_ros.perception.prompts import (
    LEXICON,
    MAX_GOAL_TERMS,
    expand_vocabulary,
    goal_terms,
    lexicon_concepts,
    prompt_list,
)

SAME = BoxGeometry(160, 120, 160, 120)
HALF = BoxGeometry(320, 240, 640, 480)  # sent at half the camera's size


def http(*detections: Any) -> str:
    return json.dumps({"detections": list(detections)})


def chat(content: Any) -> str:
    return json.dumps({"choices": [{"message": {"role": "assistant", "content": content}}]})


def test_http_reply_scaled_and_clipped() -> None:
    reply = parse_http_reply(http(
        {"label": "cup", "score": 0.9, "box": [10, 20, 30.5, 40]},
        {"label": "chair", "score": 0.4, "box": [-5, 200, 400, 260]}), HALF, 10)
    cup, chair = reply.detections
    assert (cup.label, cup.score, cup.box) == ("cup", 0.9, (20, 40, 61, 80))
    assert chair.box == (0, 400, 640, 480)  # clipped to the original image
    assert not reply.refused


def test_http_reply_refusals_each_counted() -> None:
    nan, inf = float("nan"), float("inf")
    reply = parse_http_reply(http(
        {"label": "cup", "score": 0.9, "box": [1, 1, 9, 9]},
        {"label": "cup", "score": 0.9, "box": [nan, 1, 9, 9]},
        {"label": "cup", "score": 0.9, "box": [1, 1, inf, 9]},
        {"label": "cup", "score": 0.9, "box": [1, 1, 10**400, 9]},
        {"label": "cup", "score": 0.9, "box": [9, 1, 1, 9]},        # inverted
        {"label": "cup", "score": 0.9, "box": [5, 5, 5, 9]},        # zero width
        {"label": "cup", "score": 0.9, "box": [200, 1, 300, 9]},    # off the image
        {"label": "cup", "score": 0.9, "box": [1, 1, 9]},
        {"label": "cup", "score": 0.9, "box": [1, "1", 9, 9]},
        {"label": "cup", "score": 0.9, "box": [True, 1, 9, 9]},
        {"label": "cup", "score": 0.9},
        {"label": "cup", "score": 1.5, "box": [1, 1, 9, 9]},
        {"label": "cup", "score": -0.1, "box": [1, 1, 9, 9]},
        {"label": "cup", "score": "high", "box": [1, 1, 9, 9]},
        {"label": "cup", "score": nan, "box": [1, 1, 9, 9]},
        {"label": "cup", "box": [1, 1, 9, 9]},                       # the contract needs one
        {"label": "", "score": 0.9, "box": [1, 1, 9, 9]},
        {"label": "  ", "score": 0.9, "box": [1, 1, 9, 9]},
        {"label": 7, "score": 0.9, "box": [1, 1, 9, 9]},
        {"label": "x" * (MAX_LABEL_CHARS + 1), "score": 0.9, "box": [1, 1, 9, 9]},
        "cup",
    ), SAME, 10)
    assert [d.box for d in reply.detections] == [(1, 1, 9, 9)]
    assert reply.refused == {NON_FINITE_BOX: 3, EMPTY_BOX: 3, BAD_BOX: 5, BAD_SCORE: 5,
                             BAD_LABEL: 4}


def test_more_than_max_detections_keeps_the_best() -> None:
    items = [{"label": f"thing {i}", "score": i / 10, "box": [i, 0, i + 5, 5]} for i in range(6)]
    reply = parse_http_reply(http(*items), SAME, 4)
    assert [d.label for d in reply.detections] == ["thing 5", "thing 4", "thing 3", "thing 2"]
    assert reply.refused == {TOO_MANY: 2}


@pytest.mark.parametrize("body, reason", [
    ("<html>502 Bad Gateway</html>", "not_json"),
    (b"\xff\xfe\x00garbage", "not_json"),
    ("[" * 100_000 + "]" * 100_000, "not_json"),
    ("[]", "bad_shape"),
    ('{"detections": {"label": "cup"}}', "bad_shape"),
    ('{"boxes": []}', "bad_shape"),
    (" " * (MAX_REPLY_BYTES + 1), "reply_too_large"),
])
def test_http_reply_unreadable(body: str | bytes, reason: str) -> None:
    with pytest.raises(DetectorReplyError) as err:
        parse_http_reply(body, SAME, 10)
    assert err.value.reason == reason


def test_http_reply_empty_is_nothing_seen() -> None:
    assert parse_http_reply('{"detections": []}', SAME, 10).detections == ()


QWEN = '[{"bbox_2d": [10, 20, 50, 60], "label": "cup"}, {"bbox_2d": [0, 0, 80, 40], ' \
       '"label": "chair", "score": 0.8}]'


@pytest.mark.parametrize("content", [
    QWEN,
    f"```json\n{QWEN}\n```",
    f"Sure! Here are the objects I found:\n```json\n{QWEN}\n```\nLet me know if you need more.",
    f"The boxes are {QWEN} as requested.",
    f'{{"objects": {QWEN}}}',
    QWEN.replace("bbox_2d", "bbox"),
    QWEN.replace("bbox_2d", "box_2d"),
    QWEN.replace("bbox_2d", "box"),
    '{"bbox_2d": [10, 20, 50, 60], "label": "cup"}\n{"bbox_2d": [0, 0, 80, 40], '
    '"label": "chair", "score": 0.8}',
    QWEN[:-1] + ', {"bbox_2d": [1, 2,',  # cut off by the token limit
])
def test_vlm_content_tolerated(content: str) -> None:
    reply = parse_vlm_reply(chat(content), SAME, 10, default_score=0.5)
    assert [(d.label, d.score, d.box) for d in reply.detections] == [
        ("cup", 0.5, (10, 20, 50, 60)), ("chair", 0.8, (0, 0, 80, 40))]


def test_vlm_confidence_and_content_parts() -> None:
    parts = [{"type": "text", "text": '```json\n[{"bbox_2d": [1, 2, 3, 4], "label": "mug", '},
             {"type": "text", "text": '"confidence": 0.7}]\n```'}]
    [mug] = parse_vlm_reply(chat(parts), SAME, 10, 0.5).detections
    assert (mug.label, mug.score, mug.box) == ("mug", 0.7, (1, 2, 3, 4))


@pytest.mark.parametrize("box_format, box, expected", [
    ("pixels", [80, 60, 160, 120], (160, 120, 320, 240)),    # pixels of the sent image
    ("normalized_1000", [250, 250, 500, 1000], (160, 120, 320, 480)),
    ("normalized_1", [0.25, 0.25, 0.5, 1.0], (160, 120, 320, 480)),
    ("normalized_1000", [0, 0, 1200, 500], (0, 0, 640, 240)),  # clipped
])
def test_vlm_coordinate_conventions(box_format: str, box: list[float],
                                    expected: tuple[int, int, int, int]) -> None:
    geometry = BoxGeometry(320, 240, 640, 480, box_format)
    content = json.dumps([{"bbox_2d": box, "label": "sofa"}])
    [sofa] = parse_vlm_reply(chat(content), geometry, 10, 0.5).detections
    assert sofa.box == expected


def test_vlm_empty_list_is_nothing_seen() -> None:
    assert parse_vlm_reply(chat("```json\n[]\n```"), SAME, 10, 0.5).detections == ()


@pytest.mark.parametrize("body, reason", [
    (chat("I cannot see any of those objects."), "no_boxes"),
    (chat("Values: [1, 2, 3]"), "no_boxes"),
    (chat("[" * 50_000), "no_boxes"),
    (chat("{" * (MAX_ANSWER_CHARS + 1)), "answer_too_long"),
    (chat(None), "bad_shape"),
    (json.dumps({"choices": []}), "bad_shape"),
    (json.dumps({"error": {"message": "model overloaded"}}), "bad_shape"),
    ("not json at all", "not_json"),
])
def test_vlm_reply_unreadable(body: str, reason: str) -> None:
    with pytest.raises(DetectorReplyError) as err:
        parse_vlm_reply(body, SAME, 10, 0.5)
    assert err.value.reason == reason


def test_vlm_absurd_boxes_refused() -> None:
    content = json.dumps([{"bbox_2d": [1, 1, 9, 9], "label": "cup", "score": 2},
                          {"bbox_2d": [1, 1, 9, 9]}, {"point_2d": [3, 3], "label": "cup"},
                          {"bbox_2d": [9, 9, 1, 1], "label": "cup"}])
    reply = parse_vlm_reply(chat(content), SAME, 10, 0.5)
    assert reply.detections == ()
    assert reply.refused == {BAD_SCORE: 1, BAD_LABEL: 1, BAD_BOX: 1, EMPTY_BOX: 1}


def test_content_items_prefers_the_box_list_over_other_json() -> None:
    text = 'Config {"note": 1} then [{"bbox_2d": [1, 1, 2, 2], "label": "cup"}]'
    assert content_items(text) == [{"bbox_2d": [1, 1, 2, 2], "label": "cup"}]


def test_geometry_refuses_an_unknown_format() -> None:
    with pytest.raises(ValueError):
        BoxGeometry(10, 10, 10, 10, "percent")


def test_encode_png_roundtrip_and_downscale() -> None:
    rgb = np.random.default_rng(0).integers(0, 255, (120, 160, 3), dtype=np.uint8)
    same = encode_image(rgb, "png", 1024)
    bgr = cv2.imdecode(np.frombuffer(same.data, np.uint8), cv2.IMREAD_COLOR)
    assert bgr is not None
    decoded = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    assert (same.width, same.height) == (160, 120) and np.array_equal(decoded, rgb)
    small = encode_image(rgb, "jpeg", 80, jpeg_quality=50)
    assert (small.width, small.height) == (80, 60) and small.data[:2] == b"\xff\xd8"
    with pytest.raises(ValueError):
        encode_image(rgb, "bmp")


class FakeResponse(io.BytesIO):
    def __enter__(self) -> FakeResponse:
        return self

    def __exit__(self, *args: object) -> None:
        self.close()


def test_http_backend_request_and_scaling() -> None:
    sent: list[tuple[urllib.request.Request, float]] = []

    def opener(request: urllib.request.Request, timeout: float) -> FakeResponse:
        sent.append((request, timeout))
        return FakeResponse(http({"label": "cup", "score": 0.9, "box": [10, 10, 20, 30]}
                                 ).encode())

    detector = Detector(DetectorConfig(url="http://h:1/detect", max_side=320, timeout=2.5,
                                       api_key="k3y"), opener)
    rgb = np.zeros((480, 640, 3), np.uint8)
    [cup] = detector.detect(rgb, ["cup", "chair"]).detections
    assert cup.box == (20, 20, 40, 60)
    request, timeout = sent[0]
    body = json.loads(request.data)  # type: ignore[arg-type]
    assert request.full_url == "http://h:1/detect" and timeout == 2.5
    assert request.get_header("Authorization") == "Bearer k3y"
    assert (body["width"], body["height"], body["prompts"]) == (320, 240, ["cup", "chair"])
    assert body["image"]["format"] == "png"
    png = base64.b64decode(body["image"]["data"])
    sent_image = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
    assert sent_image is not None and sent_image.shape == (240, 320, 3)


def test_vlm_backend_request() -> None:
    sent: list[dict[str, Any]] = []

    def opener(request: urllib.request.Request, timeout: float) -> FakeResponse:
        assert request.full_url == "http://vlm:8000/v1/chat/completions"
        sent.append(json.loads(request.data))  # type: ignore[arg-type]
        return FakeResponse(chat('[{"bbox_2d": [500, 500, 1000, 1000], "label": "cup"}]'
                                 ).encode())

    detector = Detector(DetectorConfig(backend="vlm", url="http://vlm:8000/v1/", model="qwen",
                                       box_format="normalized_1000", image_format="jpeg"),
                        opener)
    [cup] = detector.detect(np.zeros((100, 200, 3), np.uint8), ["cup"]).detections
    assert cup.box == (100, 50, 200, 100)
    [message] = sent[0]["messages"]
    text, image = message["content"]
    assert sent[0]["model"] == "qwen" and "cup" in text["text"] and "1000" in text["text"]
    assert image["image_url"]["url"].startswith("data:image/jpeg;base64,")


@pytest.mark.parametrize("error, reason", [
    (urllib.error.HTTPError("http://h", 500, "Internal Server Error", None, None),  # type: ignore[arg-type]
     "http_error"),
    (urllib.error.URLError(TimeoutError("timed out")), "timeout"),
    (TimeoutError("timed out"), "timeout"),
    (urllib.error.URLError(ConnectionRefusedError(111, "refused")), "unreachable"),
    (ConnectionResetError(104, "reset"), "unreachable"),
])
def test_transport_failures_are_refused_replies(error: Exception, reason: str) -> None:
    def opener(request: urllib.request.Request, timeout: float) -> FakeResponse:
        raise error

    detector = Detector(DetectorConfig(url="http://h:1/detect"), opener)
    with pytest.raises(DetectorReplyError) as err:
        detector.detect(np.zeros((10, 10, 3), np.uint8), ["cup"])
    assert err.value.reason == reason


@pytest.mark.parametrize("kwargs", [
    {"backend": "yolo"}, {"url": "ftp://h/x"}, {"backend": "vlm", "model": ""},
    {"image_format": "gif"}, {"box_format": "percent"}, {"timeout": 0.0},
])
def test_config_refused(kwargs: dict[str, Any]) -> None:
    with pytest.raises(ValueError):
        DetectorConfig(**kwargs)


def test_prompts_goal_first_then_vocabulary() -> None:
    concepts = lexicon_concepts()
    assert "cup" in concepts and "mug" not in concepts  # concept names, not synonyms
    vocabulary = expand_vocabulary([LEXICON, "Backpack", " "])
    assert vocabulary == [*concepts, "Backpack"]
    goal, bad = goal_terms("my Coffee  Mug", ["cup", "mug", "", 3, "x" * 500])
    assert goal == ["my coffee mug", "cup", "mug"] and bad == 3
    prompts = prompt_list(goal, vocabulary)
    assert prompts[:3] == ("my coffee mug", "cup", "mug") and prompts.count("cup") == 1
    assert prompts[-1] == "backpack"
    many, dropped = goal_terms("thing", [f"t{i}" for i in range(100)])
    assert len(many) == MAX_GOAL_TERMS and dropped == 101 - MAX_GOAL_TERMS
    assert expand_vocabulary([""]) == []
