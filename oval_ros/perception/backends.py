"""The detector's two backends: one colour image and text prompts out, labelled boxes back
(no ROS; urllib and cv2 only).

The plain HTTP detection contract (``backend: http``), what a Grounding DINO, OWLv2 or
YOLO-World server wraps in a few lines (docs/detector.md has a complete example)::

    POST <url>  Content-Type: application/json
    request:  {"image": {"format": "png"|"jpeg", "data": "<base64>"}, "width": W,
               "height": H, "prompts": ["cup", "chair", ...]}
    reply 200: {"detections": [{"label": str, "score": float in [0,1],
                                "box": [x_min, y_min, x_max, y_max]}]}

W x H is the size of the image as sent and boxes are in its pixels; the caller may have
downscaled the camera's image to ``max_side``, and boxes are scaled back here.

The OpenAI-compatible backend (``backend: vlm``) posts ``{url}/chat/completions`` with one
user message: a text part asking for the prompts' boxes in the grounding-VLM JSON format
and an ``image_url`` part holding the image as a ``data:`` URL (parsing in
:mod:`oval_ros.perception.boxes`).

Every failure (HTTP error, timeout, unreachable server, unreadable reply) raises
:class:`~oval_ros.perception.boxes.DetectorReplyError` with a short reason.
"""

from __future__ import annotations

import base64
import http.client
import json
import urllib.error
import urllib.request
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from oval_ros.perception.boxes import (
    BOX_FORMATS,
    MAX_REPLY_BYTES,
    BoxGeometry,
    DetectorReplyError,
    ParsedReply,
    parse_http_reply,
    parse_vlm_reply,
)

BACKENDS = ("vlm", "http")
IMAGE_FORMATS = ("png", "jpeg")

VLM_PROMPT = (
    "Detect every object in this image that is one of: {kinds}. Answer with a JSON list "
    'only, one entry per object: [{{"bbox_2d": [x1, y1, x2, y2], "label": "<kind>"}}], '
    "{coordinates}. Answer [] when none is visible."
)
COORDINATES = {
    "pixels": "coordinates in pixels of this {width}x{height} image",
    "normalized_1000": "coordinates from 0 to 1000 across the image's width and height",
    "normalized_1": "coordinates as fractions from 0 to 1 of the image's width and height",
}


@dataclass(frozen=True)
class EncodedImage:
    """An image as sent: encoded bytes, their format and the (maybe downscaled) size."""

    data: bytes
    image_format: str
    width: int
    height: int

    def base64(self) -> str:
        """The bytes as base64 text."""
        return base64.b64encode(self.data).decode("ascii")


def encode_image(rgb: NDArray[np.uint8], image_format: str = "png", max_side: int = 1024,
                 jpeg_quality: int = 90) -> EncodedImage:
    """An HxWx3 RGB image encoded as PNG or JPEG, shrunk (area interpolation) so that its
    longer side is at most ``max_side``."""
    if image_format not in IMAGE_FORMATS:
        raise ValueError(f"image format {image_format!r} is not one of {IMAGE_FORMATS}")
    h, w = rgb.shape[:2]
    image = rgb
    if max(h, w) > max_side:
        scale = max_side / max(h, w)
        size = (max(1, round(w * scale)), max(1, round(h * scale)))
        image = np.asarray(cv2.resize(rgb, size, interpolation=cv2.INTER_AREA), np.uint8)
    params = [cv2.IMWRITE_JPEG_QUALITY, jpeg_quality] if image_format == "jpeg" else []
    ok, buf = cv2.imencode(".png" if image_format == "png" else ".jpg",
                           cv2.cvtColor(image, cv2.COLOR_RGB2BGR), params)
    if not ok:
        raise DetectorReplyError("encode_failed", f"{image_format} encoding failed")
    return EncodedImage(buf.tobytes(), image_format, int(image.shape[1]), int(image.shape[0]))


@dataclass(frozen=True)
class DetectorConfig:
    """Backend settings (config/detector.yaml documents each)."""

    backend: str = "http"
    url: str = "http://127.0.0.1:8080/detect"
    model: str = ""
    # The bearer key itself (the node reads it from the environment variable it is told).
    api_key: str = ""
    timeout: float = 5.0
    max_side: int = 1024
    image_format: str = "png"
    jpeg_quality: int = 90
    box_format: str = "pixels"
    default_score: float = 0.5
    max_detections: int = 100

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise ValueError(f"backend {self.backend!r} is not one of {BACKENDS}")
        if not self.url.startswith(("http://", "https://")):
            raise ValueError(f"url {self.url!r} is not an http(s) URL")
        if self.backend == "vlm" and not self.model:
            raise ValueError("the vlm backend needs a model name")
        if self.image_format not in IMAGE_FORMATS:
            raise ValueError(f"image format {self.image_format!r} is not one of "
                             f"{IMAGE_FORMATS}")
        if self.box_format not in BOX_FORMATS:
            raise ValueError(f"box format {self.box_format!r} is not one of {BOX_FORMATS}")
        if not (self.timeout > 0.0 and self.max_side > 0 and self.max_detections > 0):
            raise ValueError("timeout, max_side and max_detections must be positive")


Opener = Callable[..., Any]


class Detector:
    """Asks the configured backend for the boxes of ``prompts`` in one image."""

    def __init__(self, config: DetectorConfig, opener: Opener = urllib.request.urlopen) -> None:
        self.config = config
        self._open = opener

    def request(self, image: EncodedImage, prompts: Sequence[str]) -> tuple[str, dict[str, Any]]:
        """The URL and JSON body of the request for this image."""
        cfg = self.config
        if cfg.backend == "http":
            return cfg.url, {
                "image": {"format": image.image_format, "data": image.base64()},
                "width": image.width, "height": image.height, "prompts": list(prompts)}
        mime = "image/png" if image.image_format == "png" else "image/jpeg"
        text = VLM_PROMPT.format(kinds=", ".join(prompts), coordinates=COORDINATES[
            cfg.box_format].format(width=image.width, height=image.height))
        content = [{"type": "text", "text": text},
                   {"type": "image_url",
                    "image_url": {"url": f"data:{mime};base64,{image.base64()}"}}]
        return cfg.url.rstrip("/") + "/chat/completions", {
            "model": cfg.model, "temperature": 0,
            "messages": [{"role": "user", "content": content}]}

    def detect(self, rgb: NDArray[np.uint8], prompts: Sequence[str]) -> ParsedReply:
        """Boxes of ``prompts`` in an RGB image, in its pixels; raises DetectorReplyError."""
        cfg = self.config
        image = encode_image(rgb, cfg.image_format, cfg.max_side, cfg.jpeg_quality)
        url, payload = self.request(image, prompts)
        body = self._post(url, payload)
        geometry = BoxGeometry(image.width, image.height, int(rgb.shape[1]), int(rgb.shape[0]),
                               cfg.box_format if cfg.backend == "vlm" else "pixels")
        if cfg.backend == "http":
            return parse_http_reply(body, geometry, cfg.max_detections)
        return parse_vlm_reply(body, geometry, cfg.max_detections, cfg.default_score)

    def _post(self, url: str, payload: dict[str, Any]) -> bytes:
        headers = {"Content-Type": "application/json"}
        if self.config.api_key:
            headers["Authorization"] = f"Bearer {self.config.api_key}"
        request = urllib.request.Request(url, data=json.dumps(payload).encode(),
                                         headers=headers, method="POST")
        # The timeout bounds each socket operation (connect, each read), as urllib's does.
        try:
            with self._open(request, timeout=self.config.timeout) as response:
                body: bytes = response.read(MAX_REPLY_BYTES + 1)
        except urllib.error.HTTPError as err:
            raise DetectorReplyError("http_error", f"HTTP {err.code} {err.reason}") from None
        except urllib.error.URLError as err:
            if isinstance(err.reason, TimeoutError):
                raise DetectorReplyError("timeout", f"no reply within {self.config.timeout:g} "
                                         "s") from None
            raise DetectorReplyError("unreachable", str(err.reason)) from None
        except TimeoutError:
            raise DetectorReplyError("timeout", f"no reply within {self.config.timeout:g} "
                                     "s") from None
        except (OSError, http.client.HTTPException) as err:
            raise DetectorReplyError("unreachable", f"{type(err).__name__}: {err}") from None
        return body
