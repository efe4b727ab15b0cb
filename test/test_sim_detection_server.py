"""The simulated detection server's core (no ROS): pixel keys, the frame store, the HTTP
contract's replies and refusals, seeded fault injection, the server on a socket."""

from __future__ import annotations

import base64
import io
import json
import socket
import time
import urllib.error
import urllib.request
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray
from PIL import Image

from sim_bridge.detection_server import (
    GARBAGE,
    DetectionHttpServer,
    DetectionService,
    FrameStore,
    Injection,
    Injector,
    RequestError,
    detections_json,
    instance_table,
    label_frame,
    parse_request,
    pixel_key,
)
from sim_bridge.drive import DelayLine
from sim_bridge.labeller import AutoLabeller, InstanceInfo, LabellerConfig, load_vocabulary
from sim_bridge.world import SEG_FLOOR, SEG_WALL

W, H = 64, 48
MS = 1_000_000
VOCAB = load_vocabulary()
INSTANCES = {1: InstanceInfo("cup", "red"), 2: InstanceInfo("sofa", "grey")}


def scene(seed: int = 0) -> tuple[NDArray[np.uint8], NDArray[np.int32], NDArray[np.float32]]:
    """A random colour image, a segmentation with two instances, wall and floor, a depth."""
    rgb = np.random.default_rng(seed).integers(0, 256, (H, W, 3), dtype=np.uint8)
    seg = np.full((H, W), SEG_WALL, dtype=np.int32)
    seg[H // 2:, :] = SEG_FLOOR
    seg[10:30, 8:28] = 1
    seg[12:40, 34:60] = 2
    seg[0:3, 0:3] = 7  # an id the table lacks: background to the labeller
    depth = np.full((H, W), 2.5, dtype=np.float32)
    return rgb, seg, depth


def labeller(noise: float = 1.0) -> AutoLabeller:
    return AutoLabeller(VOCAB, LabellerConfig(noise_scale=noise), seed=3)


def png(rgb: NDArray[np.uint8]) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(rgb).save(buf, format="PNG")
    return buf.getvalue()


def body(rgb: NDArray[np.uint8], fmt: str = "png", data: bytes | None = None,
         **overrides: Any) -> bytes:
    if data is None:
        buf = io.BytesIO()
        Image.fromarray(rgb).save(buf, format="PNG" if fmt == "png" else "JPEG")
        data = buf.getvalue()
    request: dict[str, Any] = {"image": {"format": fmt, "data": base64.b64encode(data).decode()},
                               "width": int(rgb.shape[1]), "height": int(rgb.shape[0]),
                               "prompts": ["cup", "sofa"]}
    request.update(overrides)
    return json.dumps(request).encode()


def service(injection: Injection | None = None, noise: float = 1.0) -> DetectionService:
    logs: list[tuple[str, str]] = []
    svc = DetectionService(FrameStore(4, 30 * MS), labeller(noise), injection or Injection(),
                           lambda level, text: logs.append((level, text)))
    svc.logs = logs  # type: ignore[attr-defined]
    return svc


def test_pixel_key_is_the_exact_pixels_and_shape() -> None:
    rgb, _, _ = scene()
    assert pixel_key(rgb) == pixel_key(rgb.copy())
    changed = rgb.copy()
    changed[5, 5, 1] ^= 1
    assert pixel_key(changed) != pixel_key(rgb)
    assert pixel_key(rgb.reshape(W, H, 3)) != pixel_key(rgb)  # same bytes, other shape
    with pytest.raises(ValueError, match="HxWx3 uint8"):
        pixel_key(rgb.astype(np.float32))


def test_the_store_joins_the_nearest_depth_within_the_slop_whichever_comes_first() -> None:
    rgb, seg, depth = scene()
    store = FrameStore(capacity=3, depth_slop_ns=30 * MS)
    store.add_depth(1000 * MS, depth)          # 20 ms before the colour stamp
    store.add_depth(1040 * MS, depth + 1.0)    # 40 ms after: outside the slop
    key = store.add_frame(rgb, seg, 1020 * MS, INSTANCES)
    frame = store.lookup(key)
    assert frame is not None and frame.stamp_ns == 1020 * MS
    assert frame.depth is not None and np.array_equal(frame.depth, depth)
    # a depth arriving later replaces it only when nearer
    store.add_depth(1025 * MS, depth + 2.0)
    frame = store.lookup(key)
    assert frame is not None and frame.depth is not None and float(frame.depth[0, 0]) == 4.5
    store.add_depth(1012 * MS, depth + 3.0)  # 8 ms away: farther than 5 ms
    frame = store.lookup(key)
    assert frame is not None and frame.depth is not None and float(frame.depth[0, 0]) == 4.5
    # a frame with no depth near it yet: depth None until one comes
    other, _, _ = scene(1)
    late = store.add_frame(other, seg, 2000 * MS, INSTANCES)
    pending = store.lookup(late)
    assert pending is not None and pending.depth is None
    store.add_depth(2010 * MS, depth[:10])  # wrong size: never joined
    pending = store.lookup(late)
    assert pending is not None and pending.depth is None
    store.add_depth(2010 * MS, depth)
    joined = store.lookup(late)
    assert joined is not None and joined.depth is not None
    assert store.lookup(pixel_key(scene(2)[0])) is None
    with pytest.raises(ValueError, match="segmentation"):
        store.add_frame(rgb, seg[:10], 0, INSTANCES)


def test_the_store_is_bounded_and_identical_pixels_keep_the_newest_frame() -> None:
    _, seg, _ = scene()
    store = FrameStore(capacity=2, depth_slop_ns=0)
    keys = [store.add_frame(scene(k)[0], seg, k * MS, INSTANCES) for k in range(3)]
    assert len(store) == 2 and store.lookup(keys[0]) is None
    again = store.add_frame(scene(1)[0], seg, 99 * MS, INSTANCES)
    assert again == keys[1] and len(store) == 2
    frame = store.lookup(keys[1])
    assert frame is not None and frame.stamp_ns == 99 * MS
    store.add_frame(scene(5)[0], seg, 100 * MS, INSTANCES)  # evicts keys[2], the oldest now
    assert store.lookup(keys[2]) is None and store.lookup(keys[1]) is not None
    store.clear()
    assert len(store) == 0


def test_colour_and_segmentation_pair_by_stamp_in_either_order() -> None:
    _, seg, _ = scene()
    store = FrameStore(capacity=2, depth_slop_ns=0)
    assert store.add_color(10, scene(1)[0]) is None
    assert store.add_segmentation(10, seg, INSTANCES) == pixel_key(scene(1)[0])
    assert store.add_segmentation(20, seg, INSTANCES) is None
    assert store.add_color(20, scene(2)[0]) == pixel_key(scene(2)[0])
    stored = store.lookup(pixel_key(scene(2)[0]))
    assert stored is not None and stored.stamp_ns == 20 and stored.instances == INSTANCES
    for stamp in (30, 40, 50):  # colour frames whose segmentation never comes
        assert store.add_color(stamp, scene(stamp)[0]) is None
    assert store.unpaired == 1 and store.add_segmentation(30, seg, INSTANCES) is None
    assert store.add_segmentation(40, seg, INSTANCES) == pixel_key(scene(40)[0])
    assert len(store) == 2


def test_instance_table_keeps_what_the_labeller_can_name() -> None:
    table, bad, unknown = instance_table([1, 0, 2, 70000], ["cup", "sofa", "spaceship", "bed"],
                                         ["red", "", "", ""], VOCAB)
    assert table == {1: InstanceInfo("cup", "red")} and (bad, unknown) == (2, 1)
    with pytest.raises(ValueError, match="different lengths"):
        instance_table([1], [], [], VOCAB)


def test_label_frame_is_the_labeller_seeded_by_the_frame_stamp() -> None:
    rgb, seg, depth = scene()
    store = FrameStore(2, 0)
    key = store.add_frame(rgb, seg, 1234 * MS, INSTANCES)
    store.add_depth(1234 * MS, depth)
    frame = store.lookup(key)
    assert frame is not None
    masked = np.where(seg == 7, 0, seg)
    expected = labeller().label(masked, depth, INSTANCES, frame_key=1234 * MS)
    assert label_frame(labeller(), frame) == expected
    assert label_frame(labeller(), frame) == label_frame(labeller(), frame)  # per-frame seed
    perfect = label_frame(labeller(0.0), frame)
    assert len(perfect) == 2 and {d.box for d in perfect} == {(8, 10, 28, 30), (34, 12, 60, 40)}


def test_parse_request_refuses_what_breaks_the_contract() -> None:
    rgb, _, _ = scene()
    ok = parse_request("application/json; charset=utf-8", body(rgb))
    assert np.array_equal(ok.rgb, rgb) and ok.prompts == ("cup", "sofa")
    jpeg = parse_request("application/json", body(rgb, "jpeg"))
    assert jpeg.rgb.shape == rgb.shape and not np.array_equal(jpeg.rgb, rgb)  # lossy
    cases: list[tuple[str, bytes, int, str]] = [
        ("text/plain", body(rgb), 415, "application/json"),
        ("application/json", b"{not json", 400, "not JSON"),
        ("application/json", b"[1, 2]", 400, "JSON object"),
        ("application/json", body(rgb, "gif"), 400, "format"),
        ("application/json", body(rgb, width=0), 400, "width"),
        ("application/json", body(rgb, height=True), 400, "height"),
        ("application/json", body(rgb, width=W + 1), 400, "the request says"),
        ("application/json", body(rgb, prompts=[]), 400, "prompts"),
        ("application/json", body(rgb, prompts=["cup", 3]), 400, "prompts"),
        ("application/json", body(rgb, data=b"not an image"), 400, "does not decode"),
        ("application/json", body(rgb, "jpeg", data=png(rgb)), 400, "is PNG, not JPEG"),
        ("application/json", json.dumps({"image": {"format": "png", "data": "@@@"},
                                         "width": 1, "height": 1, "prompts": ["x"]}).encode(),
         400, "base64"),
    ]
    for content_type, data, status, words in cases:
        with pytest.raises(RequestError, match=words) as err:
            parse_request(content_type, data)
        assert err.value.status == status, words


def test_a_huge_declared_canvas_is_refused_before_decoding() -> None:
    big = np.zeros((1, 5000, 3), dtype=np.uint8)
    with pytest.raises(RequestError, match="at most 4096") as err:
        parse_request("application/json", body(big))
    assert err.value.status == 400


def test_the_service_answers_known_frames_and_refuses_the_rest() -> None:
    rgb, seg, depth = scene()
    svc = service()
    key = svc.store.add_frame(rgb, seg, 500 * MS, INSTANCES)
    reply = svc.handle("POST", "/detect", "application/json", body(rgb))
    assert reply.status == 503 and b"depth" in reply.body  # not joined yet
    svc.store.add_depth(510 * MS, depth)
    reply = svc.handle("POST", "/detect", "application/json", body(rgb))
    assert reply.status == 200 and reply.content_type == "application/json"
    frame = svc.store.lookup(key)
    assert frame is not None
    assert reply.body == detections_json(label_frame(svc.labeller, frame))
    detections = json.loads(reply.body)["detections"]
    assert detections, "the labeller names something in this frame"
    for d in detections:
        x0, y0, x1, y1 = d["box"]
        assert 0 <= x0 < x1 <= W and 0 <= y0 < y1 <= H and 0.0 <= d["score"] <= 1.0
        assert isinstance(d["label"], str) and d["label"]
    unknown = svc.handle("POST", "/detect", "application/json", body(scene(9)[0]))
    assert unknown.status == 404 and "pixels" in json.loads(unknown.body)["error"]
    assert svc.handle("POST", "/other", "application/json", body(rgb)).status == 404
    assert svc.handle("GET", "/detect", "", b"").status == 405
    assert svc.handle("POST", "/detect", "text/plain", body(rgb)).status == 415
    assert svc.snapshot() == (1, 5)
    assert svc.counts["unknown_image"] == 1 and svc.counts["no_depth"] == 1
    assert sum(level == "warn" for level, _ in svc.logs) == 5  # type: ignore[attr-defined]


def test_injected_faults_follow_their_rates_and_the_seed() -> None:
    cfg = Injection(latency=0.2, latency_jitter=0.1, error_rate=0.2, timeout_rate=0.1,
                    garbage_rate=0.05, seed=11)
    n = 4000
    first = Injector(cfg).draw()  # a fresh stream starts the same
    injector = Injector(cfg)
    draws = [injector.draw() for _ in range(n)]
    assert draws[0] == first
    again = Injector(cfg)
    assert [again.draw() for _ in range(n)] == draws
    other = Injector(Injection(**{**cfg.__dict__, "seed": 12}))
    assert [other.draw() for _ in range(50)] != draws[:50]
    for outcome, rate in (("error", 0.2), ("timeout", 0.1), ("garbage", 0.05), ("", 0.65)):
        share = sum(f.outcome == outcome for f in draws) / n
        assert abs(share - rate) < 4 * (rate * (1 - rate) / n) ** 0.5, (outcome, share)
    delays = np.array([f.delay for f in draws])
    assert delays.min() >= 0.2 and delays.max() <= 0.3
    assert abs(delays.mean() - 0.25) < 0.005
    # raising one rate moves only the outcomes of its own band
    more = Injector(Injection(**{**cfg.__dict__, "garbage_rate": 0.1}))
    changed = [a.outcome != b.outcome for a, b in zip(draws, (more.draw() for _ in range(n)),
                                                       strict=True)]
    assert all(draws[i].outcome == "" for i in range(n) if changed[i])
    for bad in ({"error_rate": 0.7, "timeout_rate": 0.4}, {"garbage_rate": -0.1},
                {"latency": -1.0}):
        with pytest.raises(ValueError):
            Injection(**bad)  # type: ignore[arg-type]


def test_the_service_returns_each_injected_fault() -> None:
    rgb, seg, depth = scene()
    for rates, status, reason in (({"error_rate": 1.0}, 500, "injected_error"),
                                  ({"timeout_rate": 1.0, "hang_time": 0.0}, 504,
                                   "injected_timeout"),
                                  ({"garbage_rate": 1.0}, 200, "injected_garbage")):
        svc = service(Injection(**rates))  # type: ignore[arg-type]
        svc.store.add_frame(rgb, seg, 0, INSTANCES)
        svc.store.add_depth(0, depth)
        reply = svc.handle("POST", "/detect", "application/json", body(rgb))
        assert reply.status == status and svc.counts[reason] == 1
        if reason == "injected_garbage":
            assert reply.body == GARBAGE
            with pytest.raises(ValueError):
                json.loads(reply.body)
    # malformed requests are refused before any fault is drawn
    svc = service(Injection(error_rate=1.0))
    assert svc.handle("POST", "/detect", "application/json", b"{").status == 400


def post(port: int, data: bytes, timeout: float = 10.0,
         content_type: str = "application/json") -> tuple[int, bytes]:
    req = urllib.request.Request(f"http://127.0.0.1:{port}/detect", data=data,
                                 headers={"Content-Type": content_type}, method="POST")
    try:
        with urllib.request.urlopen(req, timeout=timeout) as answer:
            return int(answer.status), bytes(answer.read())
    except urllib.error.HTTPError as err:
        return int(err.code), bytes(err.read())


def test_the_http_server_serves_the_contract_and_stops_promptly() -> None:
    rgb, seg, depth = scene()
    svc = service(Injection(latency=0.05))
    svc.store.add_frame(rgb, seg, 7 * MS, INSTANCES)
    svc.store.add_depth(7 * MS, depth)
    server = DetectionHttpServer(svc, 0)
    try:
        begin = time.monotonic()
        status, reply = post(server.port, body(rgb))
        assert status == 200 and time.monotonic() - begin >= 0.05
        frame = svc.store.lookup(pixel_key(rgb))
        assert frame is not None
        assert reply == detections_json(label_frame(svc.labeller, frame))
        status, reply = post(server.port, body(scene(4)[0]))
        assert status == 404 and "error" in json.loads(reply)
        assert post(server.port, b"{}", content_type="text/plain")[0] == 415
    finally:
        server.close()
    with pytest.raises(OSError):
        post(server.port, body(rgb), timeout=1.0)


def test_a_hang_outlasts_the_client_timeout_and_shutdown_releases_it() -> None:
    rgb, _, _ = scene()
    svc = service(Injection(timeout_rate=1.0, hang_time=30.0))
    server = DetectionHttpServer(svc, 0)
    try:
        with pytest.raises((TimeoutError, socket.timeout, urllib.error.URLError)):
            # Long enough for the server to reach the hang on a busy machine, far shorter
            # than the hang: the client gives up first.
            post(server.port, body(rgb), timeout=2.0)
    finally:
        begin = time.monotonic()
        server.close()
        assert time.monotonic() - begin < 5.0
    # The request's thread, released by close(), counts its outcome on its own time.
    deadline = time.monotonic() + 5.0
    while svc.snapshot() != (0, 1) and time.monotonic() < deadline:
        time.sleep(0.01)
    assert svc.snapshot() == (0, 1) and svc.counts["injected_timeout"] == 1


def test_delay_line_releases_items_when_due_in_order() -> None:
    line = DelayLine(delay_ns=50, capacity=3)
    line.push(0, "a")
    line.push(10, "b")
    assert line.due(49) == [] and line.due(50) == ["a"] and len(line) == 1
    line.push(20, "c")
    line.push(30, "d")
    with pytest.raises(OverflowError):
        line.push(40, "e")
    assert line.due(1000) == ["b", "c", "d"] and len(line) == 0
    assert DelayLine(0, 1).due(0) == []
    now = DelayLine(0, 1)
    now.push(5, "x")
    assert now.due(5) == ["x"]
    with pytest.raises(ValueError):
        DelayLine(-1, 1)
