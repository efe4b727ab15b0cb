"""A stand-in for a GPU detection model: the HTTP detection contract answered from what the
simulator rendered (no ROS; the evaluator's side of a rehearsal).

The contract (what a Grounding DINO / OWLv2 / YOLO-World server wrapped for the ``detector``
node answers)::

    POST /detect   Content-Type: application/json
    {"image": {"format": "png" | "jpeg", "data": "<base64>"}, "width": W, "height": H,
     "prompts": ["cup", ...]}
    200: {"detections": [{"label": str, "score": float in [0, 1],
                          "box": [x_min, y_min, x_max, y_max]}]}   (pixels, max exclusive)

Errors are JSON ``{"error": "..."}`` with 400 (malformed request), 404 (unknown path, or an
image whose exact pixels match no recent frame), 413 (body too large), 415 (not JSON), 503
(the frame's depth has not arrived yet), and the injected faults below.

Recent frames (colour pixels, the evaluator's segmentation stamped like the colour frame,
the depth frame nearest in time within ``depth_slop_ns``, the instance table) are kept in a
bounded store keyed by a hash of the exact RGB pixels: a PNG comes back bit-identical, a
JPEG does not and so matches nothing. Detections are the simulator's noise-model labeller
(:class:`sim_bridge.labeller.AutoLabeller`) on the matched frame, seeded by the frame's
colour stamp (``frame_key``) as ``auto_labeller`` seeds it by its frame's stamp; like a model
run in auto-label mode, every visible instance is named whatever the prompts ask.

Fault injection (:class:`Injection`, one seeded stream of draws per request): ``latency``
plus a uniform extra in [0, ``latency_jitter``] before every answer; with probability
``error_rate`` an HTTP 500, ``timeout_rate`` a hang of ``hang_time`` (longer than the
client's timeout) before a 504, ``garbage_rate`` a 200 whose body is not JSON.
"""

from __future__ import annotations

import base64
import binascii
import hashlib
import io
import json
import threading
from collections import Counter, OrderedDict, deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image, UnidentifiedImageError

from oval_ros.detections import Detection
from sim_bridge.labeller import AutoLabeller, InstanceInfo, Vocabulary

# Largest instance id taken from a segmentation class table: the simulator numbers its
# objects from 1, and the labeller's per-id tables are as long as the largest id in a frame.
MAX_INSTANCE_ID = 65535
# Largest request body (a 1920x1080 PNG in base64 is at most ~8 MiB).
MAX_BODY_BYTES = 32 * 2**20
# Largest image side decoded: a tiny PNG may declare a huge canvas (a decompression bomb).
MAX_SIDE = 4096
FORMATS = {"png": "PNG", "jpeg": "JPEG"}


def pixel_key(rgb: NDArray[np.uint8]) -> str:
    """Hash of an HxWx3 uint8 RGB image's exact pixels (and its shape)."""
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"need an HxWx3 uint8 image, got {rgb.dtype} {rgb.shape}")
    digest = hashlib.sha256(f"{rgb.shape[0]}x{rgb.shape[1]}:".encode())
    digest.update(np.ascontiguousarray(rgb).tobytes())
    return digest.hexdigest()


def instance_table(
    ids: Sequence[int], categories: Sequence[str], color_names: Sequence[str],
    vocabulary: Vocabulary,
) -> tuple[dict[int, InstanceInfo], int, int]:
    """A segmentation class table as the labeller's instances, with the number of ids
    outside 1..MAX_INSTANCE_ID and of categories outside the vocabulary left out."""
    if not len(ids) == len(categories) == len(color_names):
        raise ValueError("parallel arrays of different lengths")
    instances: dict[int, InstanceInfo] = {}
    bad_ids = unknown = 0
    for i, c, n in zip(ids, categories, color_names, strict=True):
        if not 1 <= int(i) <= MAX_INSTANCE_ID:
            bad_ids += 1
        elif str(c) not in vocabulary.wordings:
            unknown += 1  # the labeller has no wording for it: it could not name it
        else:
            instances[int(i)] = InstanceInfo(str(c), str(n))
    return instances, bad_ids, unknown


@dataclass(frozen=True)
class LabelInput:
    """What the labeller needs for one stored frame."""

    stamp_ns: int
    seg: NDArray[np.int32]
    depth: NDArray[np.float32] | None
    instances: Mapping[int, InstanceInfo]


@dataclass
class _Entry:
    stamp_ns: int
    seg: NDArray[np.int32]
    instances: Mapping[int, InstanceInfo]
    depth: NDArray[np.float32] | None = None
    depth_stamp_ns: int | None = None

    def offer(self, stamp_ns: int, depth: NDArray[np.float32], slop_ns: int) -> None:
        """Take ``depth`` if it is within the slop and nearer in time than the one held."""
        gap = abs(stamp_ns - self.stamp_ns)
        if depth.shape != self.seg.shape or gap > slop_ns:
            return
        if self.depth_stamp_ns is None or gap < abs(self.depth_stamp_ns - self.stamp_ns):
            self.depth, self.depth_stamp_ns = depth, stamp_ns


class FrameStore:
    """The ``capacity`` newest frames by pixel key, each joined to the depth frame nearest
    in time (within ``depth_slop_ns``), whichever arrives first. Colour and segmentation
    arrive apart (:meth:`add_color`, :meth:`add_segmentation`) with one stamp and are paired
    here; frames are found later by their pixels, never emitted, so this is a store rather
    than a synchroniser. Thread-safe: the ROS callbacks add, the HTTP threads look up."""

    def __init__(self, capacity: int, depth_slop_ns: int) -> None:
        if capacity < 1 or depth_slop_ns < 0:
            raise ValueError("need capacity >= 1 and depth_slop_ns >= 0")
        self.capacity = capacity
        self.depth_slop_ns = depth_slop_ns
        self._frames: OrderedDict[str, _Entry] = OrderedDict()
        # Depth frames kept for colour frames still to come (a colour frame is delayed).
        self._depths: deque[tuple[int, NDArray[np.float32]]] = deque(maxlen=capacity)
        # Halves of a frame waiting for the other, by stamp: a colour image (delayed) or a
        # segmentation with its instance table.
        self._colors: OrderedDict[int, NDArray[np.uint8]] = OrderedDict()
        self._segs: OrderedDict[int, tuple[NDArray[np.int32], Mapping[int, InstanceInfo]]] = (
            OrderedDict())
        self.unpaired = 0  # halves dropped unpaired (the other never came)
        self._lock = threading.Lock()

    def __len__(self) -> int:
        with self._lock:
            return len(self._frames)

    def add_frame(self, rgb: NDArray[np.uint8], seg: NDArray[np.int32], stamp_ns: int,
                  instances: Mapping[int, InstanceInfo]) -> str:
        """Store a colour frame's segmentation under its pixel key (returned); identical
        pixels replace the older frame (a robot standing still)."""
        if seg.shape != rgb.shape[:2]:
            raise ValueError(f"segmentation {seg.shape} vs colour {rgb.shape[:2]}")
        key = pixel_key(rgb)
        entry = _Entry(stamp_ns, seg, instances)
        with self._lock:
            for depth_ns, depth in self._depths:
                entry.offer(depth_ns, depth, self.depth_slop_ns)
            self._frames.pop(key, None)
            self._frames[key] = entry
            while len(self._frames) > self.capacity:
                self._frames.popitem(last=False)
        return key

    def add_color(self, stamp_ns: int, rgb: NDArray[np.uint8]) -> str | None:
        """A colour image; stored (its pixel key returned) once its segmentation is here."""
        with self._lock:
            half = self._segs.pop(stamp_ns, None)
            if half is None:
                self._wait(self._colors, stamp_ns, rgb)
                return None
        return self.add_frame(rgb, half[0], stamp_ns, half[1])

    def add_segmentation(self, stamp_ns: int, seg: NDArray[np.int32],
                         instances: Mapping[int, InstanceInfo]) -> str | None:
        """The ground-truth segmentation of a colour frame (same stamp) and the instance
        table in force; stored (pixel key returned) once the colour image is here."""
        with self._lock:
            rgb = self._colors.pop(stamp_ns, None)
            if rgb is None:
                self._wait(self._segs, stamp_ns, (seg, instances))
                return None
        return self.add_frame(rgb, seg, stamp_ns, instances)

    def _wait(self, halves: OrderedDict[int, Any], stamp_ns: int, item: Any) -> None:
        halves[stamp_ns] = item
        while len(halves) > self.capacity:
            halves.popitem(last=False)
            self.unpaired += 1

    def add_depth(self, stamp_ns: int, depth: NDArray[np.float32]) -> None:
        """Keep a depth frame and join it to the stored frames it is nearest to."""
        with self._lock:
            self._depths.append((stamp_ns, depth))
            for entry in self._frames.values():
                entry.offer(stamp_ns, depth, self.depth_slop_ns)

    def lookup(self, key: str) -> LabelInput | None:
        """The stored frame of a pixel key, or None."""
        with self._lock:
            entry = self._frames.get(key)
            if entry is None:
                return None
            return LabelInput(entry.stamp_ns, entry.seg, entry.depth, entry.instances)

    def clear(self) -> None:
        """Forget every frame (a new world: the old instance ids mean nothing now)."""
        with self._lock:
            self._frames.clear()
            self._depths.clear()
            self._colors.clear()
            self._segs.clear()


def label_frame(labeller: AutoLabeller, frame: LabelInput) -> list[Detection]:
    """The labeller on a stored frame, seeded by its stamp (as ``auto_labeller`` does);
    ids outside the instance table are background, so a stray id cannot size its tables."""
    if frame.depth is None:
        raise ValueError("the frame has no depth")
    known = np.array(sorted(frame.instances), dtype=np.int32)
    seg = np.where((frame.seg <= 0) | np.isin(frame.seg, known), frame.seg, 0)
    return labeller.label(seg, frame.depth, frame.instances, frame_key=frame.stamp_ns)


class RequestError(ValueError):
    """A request refused with an HTTP status."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


@dataclass(frozen=True)
class DetectRequest:
    """A parsed, validated ``/detect`` request: the decoded image and the prompts."""

    rgb: NDArray[np.uint8]
    prompts: tuple[str, ...]


def _positive_int(value: object, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
        raise RequestError(400, f"{name} must be a positive integer")
    return value


def parse_request(content_type: str, body: bytes) -> DetectRequest:
    """Validate and decode a request body (RequestError with the status otherwise)."""
    if content_type.split(";")[0].strip().lower() != "application/json":
        raise RequestError(415, f"Content-Type must be application/json, got {content_type!r}")
    try:
        request = json.loads(body)
    except (ValueError, UnicodeDecodeError) as err:
        raise RequestError(400, f"body is not JSON: {err}") from None
    if not isinstance(request, dict):
        raise RequestError(400, "body must be a JSON object")
    image = request.get("image")
    if not isinstance(image, dict) or image.get("format") not in FORMATS or not isinstance(
            image.get("data"), str):
        raise RequestError(400, 'image must be {"format": "png" | "jpeg", "data": base64}')
    width = _positive_int(request.get("width"), "width")
    height = _positive_int(request.get("height"), "height")
    prompts = request.get("prompts")
    if not isinstance(prompts, list) or not prompts or not all(
            isinstance(p, str) and p.strip() for p in prompts):
        raise RequestError(400, "prompts must be a non-empty list of non-empty strings")
    try:
        raw = base64.b64decode(image["data"], validate=True)
    except (binascii.Error, ValueError) as err:
        raise RequestError(400, f"image data is not base64: {err}") from None
    return DetectRequest(_decode(raw, FORMATS[image["format"]], width, height), tuple(prompts))


def _decode(raw: bytes, fmt: str, width: int, height: int) -> NDArray[np.uint8]:
    try:
        with Image.open(io.BytesIO(raw)) as img:
            if img.format != fmt:
                raise RequestError(400, f"image data is {img.format}, not {fmt}")
            if max(img.size) > MAX_SIDE:
                raise RequestError(400, f"image of {img.size[0]}x{img.size[1]} pixels: each "
                                   f"side must be at most {MAX_SIDE}")
            if img.size != (width, height):
                raise RequestError(400, f"image is {img.size[0]}x{img.size[1]}, the request "
                                   f"says {width}x{height}")
            return np.asarray(img.convert("RGB"), dtype=np.uint8)
    except (UnidentifiedImageError, OSError, SyntaxError) as err:
        raise RequestError(400, f"image data does not decode as {fmt}: {err}") from None


def detections_json(detections: Sequence[Detection]) -> bytes:
    """The 200 reply body of the contract."""
    return json.dumps({"detections": [
        {"label": d.label, "score": float(d.score), "box": [int(v) for v in d.box]}
        for d in detections]}).encode()


@dataclass(frozen=True)
class Injection:
    """Latency and faults of the stand-in model (seconds, probabilities per request)."""

    latency: float = 0.0
    latency_jitter: float = 0.0
    error_rate: float = 0.0
    timeout_rate: float = 0.0
    garbage_rate: float = 0.0
    hang_time: float = 10.0
    seed: int = 0

    def __post_init__(self) -> None:
        if not (self.latency >= 0.0 and self.latency_jitter >= 0.0 and self.hang_time >= 0.0):
            raise ValueError("latency, latency_jitter and hang_time must be >= 0")
        rates = (self.error_rate, self.timeout_rate, self.garbage_rate)
        if not all(0.0 <= r <= 1.0 for r in rates) or sum(rates) > 1.0:
            raise ValueError(f"error, timeout and garbage rates {rates} must lie in [0, 1] "
                             "and sum to at most 1")


@dataclass(frozen=True)
class Fault:
    """What one request gets: a delay (s) and an outcome ('', 'error', 'timeout',
    'garbage')."""

    delay: float
    outcome: str


class Injector:
    """Draws each request's :class:`Fault` from one seeded stream (thread-safe)."""

    def __init__(self, config: Injection) -> None:
        self.config = config
        self._rng = np.random.default_rng(config.seed)
        self._lock = threading.Lock()

    def draw(self) -> Fault:
        """The next request's fault: two variates per request, so one rate's change moves
        only its own outcomes."""
        c = self.config
        with self._lock:
            u, v = self._rng.random(2)
        delay = c.latency + c.latency_jitter * float(v)
        for outcome, upper in (("error", c.error_rate),
                               ("timeout", c.error_rate + c.timeout_rate),
                               ("garbage", c.error_rate + c.timeout_rate + c.garbage_rate)):
            if u < upper:
                return Fault(delay, outcome)
        return Fault(delay, "")


@dataclass(frozen=True)
class Reply:
    """An HTTP answer."""

    status: int
    content_type: str
    body: bytes


def error_reply(status: int, message: str) -> Reply:
    """A JSON error answer."""
    return Reply(status, "application/json", json.dumps({"error": message}).encode())


# What a garbage reply sends: a 200 that is not JSON, as a misconfigured proxy would.
GARBAGE = b"<html><body>502 Bad Gateway</body></html>"


class DetectionService:
    """The contract's logic: validate, inject, look up, label. ``log(level, text)`` reports
    every failed request ('warn') and nothing per served one; :attr:`counts` has 'served'
    and one key per failure reason."""

    def __init__(self, store: FrameStore, labeller: AutoLabeller, injection: Injection,
                 log: Callable[[str, str], None]) -> None:
        self.store = store
        self.labeller = labeller
        self.injector = Injector(injection)
        self._log = log
        self._stopping = threading.Event()
        self._lock = threading.Lock()
        self.counts: Counter[str] = Counter()

    def stop(self) -> None:
        """Release requests waiting out a latency or a hang (at shutdown)."""
        self._stopping.set()

    def snapshot(self) -> tuple[int, int]:
        """(served, failed) so far."""
        with self._lock:
            served = self.counts["served"]
            return served, sum(self.counts.values()) - served

    def _count(self, reason: str, reply: Reply, detail: str = "") -> Reply:
        with self._lock:
            self.counts[reason] += 1
            count = self.counts[reason]
        if reason != "served":
            self._log("warn", f"request failed ({reason}, HTTP {reply.status}): {detail} "
                      f"[{count} so far]")
        return reply

    def refuse(self, status: int, message: str) -> Reply:
        """A request refused before it reached :meth:`handle` (its framing was wrong)."""
        return self._count("bad_request", error_reply(status, message), message)

    def handle(self, method: str, path: str, content_type: str, body: bytes) -> Reply:
        """Answer one HTTP request."""
        if path.split("?")[0] != "/detect":
            return self._count("unknown_path", error_reply(404, f"no such path {path!r}"),
                               path)
        if method != "POST":
            return self._count("bad_method", error_reply(405, "use POST"), method)
        try:
            request = parse_request(content_type, body)
        except RequestError as err:
            return self._count("bad_request", error_reply(err.status, str(err)), str(err))
        fault = self.injector.draw()
        if self._stopping.wait(fault.delay):
            return self._count("shutdown", error_reply(503, "shutting down"))
        if fault.outcome == "error":
            return self._count("injected_error", error_reply(500, "injected error"))
        if fault.outcome == "timeout":
            self._stopping.wait(self.injector.config.hang_time)
            return self._count("injected_timeout", error_reply(504, "injected hang"))
        if fault.outcome == "garbage":
            return self._count("injected_garbage", Reply(200, "text/html", GARBAGE))
        frame = self.store.lookup(pixel_key(request.rgb))
        if frame is None:
            return self._count("unknown_image", error_reply(
                404, "no recent frame has exactly these pixels (send PNG, unscaled)"))
        if frame.depth is None:
            return self._count("no_depth", error_reply(
                503, "the frame's depth has not arrived yet"))
        detections = label_frame(self.labeller, frame)
        return self._count("served", Reply(200, "application/json",
                                           detections_json(detections)))


class DetectionHttpServer:
    """:class:`DetectionService` on 127.0.0.1:``port`` (0: any free port), served by a
    ThreadingHTTPServer in a daemon thread until :meth:`close`."""

    def __init__(self, service: DetectionService, port: int) -> None:
        self.service = service
        handler = type("DetectHandler", (_Handler,), {"service": service})
        self._server = ThreadingHTTPServer(("127.0.0.1", port), handler)
        self.port = int(self._server.server_address[1])
        self._thread = threading.Thread(target=self._server.serve_forever,
                                        kwargs={"poll_interval": 0.1}, daemon=True,
                                        name="sim_detection_http")
        self._thread.start()

    def close(self) -> None:
        """Release waiting requests, stop serving, close the socket."""
        self.service.stop()
        self._server.shutdown()
        self._server.server_close()
        self._thread.join(timeout=5.0)


class _Handler(BaseHTTPRequestHandler):
    service: DetectionService

    def do_POST(self) -> None:
        try:
            length = int(self.headers.get("Content-Length", ""))
        except ValueError:
            self._send(self.service.refuse(411, "Content-Length required"))
            return
        if not 0 <= length <= MAX_BODY_BYTES:
            self.close_connection = True  # the body is not read
            self._send(self.service.refuse(
                413, f"body of {length} bytes (at most {MAX_BODY_BYTES})"))
            return
        body = self.rfile.read(length)
        self._send(self.service.handle("POST", self.path,
                                       self.headers.get("Content-Type", ""), body))

    def do_GET(self) -> None:
        self._send(self.service.handle("GET", self.path, "", b""))

    def _send(self, reply: Reply) -> None:
        try:
            self.send_response(reply.status)
            self.send_header("Content-Type", reply.content_type)
            self.send_header("Content-Length", str(len(reply.body)))
            self.end_headers()
            self.wfile.write(reply.body)
        except (BrokenPipeError, ConnectionResetError):
            pass  # the client gave up (its timeout): nothing left to answer

    def log_message(self, format: str, *args: object) -> None:
        """Silenced: the service logs failures through the node's logger."""
