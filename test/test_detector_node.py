"""Topic level: the detector node as a process against a local server of the HTTP detection
contract that answers well, with HTTP 500, not at all (beyond the timeout) and garbage."""

from __future__ import annotations

import base64
import json
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
import yaml
from conftest import Probe, Processes, executable, wait_until
from oval_interfaces.msg import Detections, NavigationStatus
from sensor_msgs.msg import Image
from std_msgs.msg import Header

from oval_ros import qos
from oval_ros.ros_convert import numpy_to_image, seconds_to_stamp, stamp_to_ns

TIMEOUT = 0.5
# What the server does with its n-th request (then "valid" for good).
SCRIPT = ["valid", "http_500", "hang", "garbage"]
# The frames' colour as sent (blue, green, red): blue and green carry the frame's index.
RED = 200


@dataclass
class Served:
    """What the test server saw: one record per request."""

    lock: threading.Lock = field(default_factory=threading.Lock)
    requests: list[dict[str, Any]] = field(default_factory=list)
    running: int = 0
    most_running: int = 0


class ContractServer(ThreadingHTTPServer):
    daemon_threads = True

    def __init__(self) -> None:
        super().__init__(("127.0.0.1", 0), Handler)
        self.served = Served()


class Handler(BaseHTTPRequestHandler):
    server: ContractServer

    def log_message(self, format: str, *args: Any) -> None:
        """Quiet: the test reads the records, not a log."""

    def do_POST(self) -> None:
        served = self.server.served
        body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
        png = base64.b64decode(body["image"]["data"])
        bgr = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
        assert bgr is not None
        blue, green, red = (int(v) for v in bgr[0, 0])
        index = blue + 256 * green
        with served.lock:
            n = len(served.requests)
            mode = SCRIPT[n] if n < len(SCRIPT) else "valid"
            served.requests.append({
                "mode": mode, "frame": index, "colour_ok": red == RED,
                "size": (body["width"], body["height"], bgr.shape[1], bgr.shape[0]),
                "prompts": body["prompts"], "format": body["image"]["format"]})
            # A hung request is abandoned by the node at its timeout: not in flight for it.
            served.running += mode != "hang"
            served.most_running = max(served.most_running, served.running)
        try:
            if mode == "hang":
                time.sleep(TIMEOUT * 3)
            if mode == "http_500":
                self.send_error(500, "model crashed")
                return
            reply = b"<html>oops</html>" if mode == "garbage" else json.dumps({"detections": [
                {"label": f"cup {index}", "score": 0.75, "box": [10, 10, 40, 30]},
                {"label": "ghost", "score": 0.5, "box": [90, 90, 99, 99]},  # off the image
            ]}).encode()
            self.send_response(200)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(reply)))
            self.end_headers()
            self.wfile.write(reply)
        except (BrokenPipeError, ConnectionResetError):
            pass  # the node gave up on a hung request: what the hang is for
        finally:
            with served.lock:
                served.running -= mode != "hang"


@pytest.fixture
def server() -> Iterator[ContractServer]:
    srv = ContractServer()
    thread = threading.Thread(target=srv.serve_forever, daemon=True)
    thread.start()
    yield srv
    srv.shutdown()
    srv.server_close()


def frame(index: int, t: float) -> Image:
    """A 160x120 frame whose colour says its index; even frames rgb8, odd ones bgr8."""
    header = Header(stamp=seconds_to_stamp(t), frame_id="camera_color_optical_frame")
    bgr = np.zeros((120, 160, 3), np.uint8)
    bgr[:] = (index % 256, index // 256, RED)
    if index % 2:
        return numpy_to_image(bgr, "bgr8", header)
    return numpy_to_image(bgr[:, :, ::-1], "rgb8", header)


def test_detector_serves_through_failures_with_the_goal_in_the_prompt(
    processes: Processes, probe: Probe, server: ContractServer, tmp_path: Path
) -> None:
    params = tmp_path / "detector.yaml"
    params.write_text(yaml.safe_dump({"/**": {"ros__parameters": {
        "backend": "http", "url": f"http://127.0.0.1:{server.server_port}/detect",
        "timeout": TIMEOUT, "max_side": 80, "vocabulary": ["lexicon:", "Backpack"],
        "reliable_sensors": True}}}))
    processes.start([executable("detector"), "--ros-args", "--params-file", str(params)],
                    "detector")
    node = probe.node
    images = node.create_publisher(Image, "camera/color/image_raw", qos.SENSOR_PUB)
    status = node.create_publisher(NavigationStatus, "navigation/status", qos.LATCHED)
    received: list[Detections] = []
    node.create_subscription(Detections, "detections", received.append, qos.SENSOR_SUB)
    assert probe.wait(lambda: images.get_subscription_count() > 0
                      and node.count_publishers("detections") > 0, 30), \
        processes.log_text("detector")
    stamps: dict[int, int] = {}
    sent = [0]

    def publish_frame() -> None:
        i = sent[0]
        msg = frame(i, 100.0 + 0.1 * i)
        stamps[i] = stamp_to_ns(msg.header.stamp)
        images.publish(msg)
        sent[0] += 1
        probe.spin_once()

    def requests() -> list[dict[str, Any]]:
        with server.served.lock:
            return list(server.served.requests)

    # No goal yet: the vocabulary only, the lexicon's concept names and the extra word.
    assert wait_until(lambda: bool(received), 30, publish_frame), \
        processes.log_text("detector")
    first = requests()[0]
    assert first["mode"] == "valid" and "chair" in first["prompts"]
    assert first["prompts"][-1] == "backpack" and "mug" not in first["prompts"]
    assert first["size"] == (80, 60, 80, 60) and first["format"] == "png"
    [cup] = received[0].detections  # the off-image box was refused
    assert cup.label == f"cup {first['frame']}" and cup.score == pytest.approx(0.75)
    assert stamp_to_ns(received[0].header.stamp) == stamps[first["frame"]]
    assert received[0].header.frame_id == "camera_color_optical_frame"
    # Sent at 80x60, boxes scaled back to the 160x120 frame.
    assert (cup.box.x_offset, cup.box.y_offset, cup.box.width, cup.box.height) == (
        20, 20, 60, 40)
    # Refused: not a colour encoding. Sent only now that a frame came through: the detector's
    # reader may match this writer well after this writer matched it (seen under load), and
    # an image sent before that is gone from the writer's history by then.
    images.publish(numpy_to_image(np.zeros((120, 160), np.uint8), "mono8", Header(
        stamp=seconds_to_stamp(100.0 + 0.1 * sent[0] - 0.05),
        frame_id="camera_color_optical_frame")))
    assert probe.wait(lambda: "dropped input (bad_image)" in processes.log_text("detector"),
                      10), processes.log_text("detector")

    # A goal: its typed text and resolved terms go first.
    status.publish(NavigationStatus(state=NavigationStatus.STATE_EXPLORING,
                                    goal="my favourite Mug", terms=["cup", "mug", "coffee cup"]))
    goal_words = ["my favourite mug", "cup", "mug", "coffee cup"]

    def served_goal_after_failures() -> bool:
        done = len(requests()) > len(SCRIPT) and any(
            r["prompts"][:4] == goal_words for r in requests())
        return done and len(received) >= 2 and stamp_to_ns(received[-1].header.stamp) > \
            stamps[first["frame"]]

    assert wait_until(served_goal_after_failures, 60, publish_frame), \
        processes.log_text("detector")
    # Every result carries its own frame's stamp, and only valid replies gave one.
    valid = {r["frame"] for r in requests() if r["mode"] == "valid"}
    for msg in received:
        [det] = msg.detections
        index = int(det.label.split()[1])
        assert index in valid and stamp_to_ns(msg.header.stamp) == stamps[index]

    # The goal is done: its words leave the prompt.
    status.publish(NavigationStatus(state=NavigationStatus.STATE_DONE, goal="my favourite Mug",
                                    terms=["cup", "mug", "coffee cup"]))
    seen = len(requests())
    assert wait_until(lambda: any("my favourite mug" not in r["prompts"]
                                  for r in requests()[seen:]), 30, publish_frame), \
        processes.log_text("detector")

    reqs = requests()
    assert all(r["colour_ok"] for r in reqs)  # rgb8 and bgr8 frames alike
    assert server.served.most_running == 1
    assert len(reqs) < sent[0]  # newer frames replaced waiting ones
    log = processes.log_text("detector")
    for reason in ("bad_image", "http_error", "timeout", "not_json", "empty_box"):
        assert f"dropped input ({reason})" in log, reason
    assert processes.stop_all()["detector"] == 0, processes.log_text("detector")
