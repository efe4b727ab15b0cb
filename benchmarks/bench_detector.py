"""The detector node's own cost per frame against a local server of the HTTP detection
contract answering after 0 s, 0.2 s and 1 s.

Run from the repository root after ``./scripts/setup.sh``::

    source scripts/env.sh && python benchmarks/bench_detector.py [--seconds 10]

Two figures per latency:

- in process: :meth:`oval_ros.perception.backends.Detector.detect` (encode, POST, parse)
  on one 640x480 frame, minus the server's own time (decode + the latency);
- as a process: the installed ``detector`` executable fed camera frames at ``--rate`` Hz
  for ``--seconds``: frames in, requests sent, detections out, and the end-to-end latency
  from publishing a frame to receiving its detections (the server echoes the frame's index
  through the label), with the server's time subtracted as the node's overhead.

Prints the machine (CPU model, cores) first.
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from oval_ros.perception.backends import Detector, DetectorConfig

WIDTH, HEIGHT = 640, 480
LATENCIES = (0.0, 0.2, 1.0)


def machine() -> str:
    """CPU model and core count, OS and library versions."""
    model = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return (f"{model}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, "
            f"Python {sys.version.split()[0]}, OpenCV {cv2.__version__}")


def textured_frame(index: int) -> NDArray[np.uint8]:
    """A camera-like 640x480 RGB frame (blurred blocks) whose first pixel's blue and green
    carry its index, as the server reads it back."""
    rng = np.random.default_rng(index)
    small = rng.integers(0, 256, (60, 80, 3), dtype=np.uint8)
    rgb = cv2.GaussianBlur(cv2.resize(small, (WIDTH, HEIGHT), interpolation=cv2.INTER_NEAREST),
                           (3, 3), 0)
    rgb[0, 0] = (0, index // 256, index % 256)
    return np.ascontiguousarray(rgb)


class Server(ThreadingHTTPServer):
    daemon_threads = True

    def __init__(self) -> None:
        super().__init__(("127.0.0.1", 0), Handler)
        self.latency = 0.0
        self.lock = threading.Lock()
        self.requests = 0
        self.handling: list[float] = []  # the server's own time per request (s)


class Handler(BaseHTTPRequestHandler):
    server: Server

    def log_message(self, format: str, *args: Any) -> None:
        """Quiet."""

    def do_POST(self) -> None:
        t0 = time.perf_counter()
        body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
        png = base64.b64decode(body["image"]["data"])
        bgr = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
        index = 0 if bgr is None else int(bgr[0, 0, 0]) + 256 * int(bgr[0, 0, 1])
        time.sleep(self.server.latency)
        reply = json.dumps({"detections": [
            {"label": f"cup {index}", "score": 0.8, "box": [100, 100, 300, 260]},
            {"label": "chair", "score": 0.6, "box": [350, 200, 600, 470]}]}).encode()
        with self.server.lock:
            self.server.requests += 1
            self.server.handling.append(time.perf_counter() - t0)
        self.send_response(200)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(reply)))
        self.end_headers()
        self.wfile.write(reply)


def ms(values: list[float], q: float = 0.5) -> str:
    if not values:
        return "n/a"
    return f"{1e3 * float(np.quantile(values, q)):.1f}"


def in_process(server: Server, url: str, frames: int) -> tuple[list[float], list[float]]:
    """Detector.detect wall times and the server's share, one frame at a time."""
    detector = Detector(DetectorConfig(url=url, timeout=10.0))
    walls: list[float] = []
    with server.lock:
        server.handling.clear()
    for i in range(frames):
        rgb = textured_frame(i)
        t0 = time.perf_counter()
        detector.detect(rgb, ["cup", "chair"])
        walls.append(time.perf_counter() - t0)
    with server.lock:
        return walls, list(server.handling)


def as_process(server: Server, url: str, seconds: float, rate: float) -> dict[str, Any]:
    """Feed the installed detector node; count and time what comes back."""
    import rclpy
    from oval_interfaces.msg import Detections
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import Image
    from std_msgs.msg import Header

    from oval_ros import qos
    from oval_ros.ros_convert import numpy_to_image, seconds_to_stamp

    params = Path(tempfile.mkdtemp(prefix="bench_detector_")) / "detector.yaml"
    params.write_text(json.dumps({"/**": {"ros__parameters": {
        "url": url, "timeout": 10.0, "reliable_sensors": True,
        "vocabulary": ["lexicon:"]}}}))  # JSON is YAML
    exe = Path(sys.prefix) / "lib" / "oval_ros" / "detector"
    proc = subprocess.Popen([str(exe), "--ros-args", "--params-file", str(params)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node("bench_detector_probe", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    published: dict[int, float] = {}
    latencies: list[float] = []
    out = [0]

    def on_detections(msg: Detections) -> None:
        out[0] += 1
        for det in msg.detections:
            if det.label.startswith("cup "):
                index = int(det.label.split()[1])
                if index in published:
                    latencies.append(time.perf_counter() - published[index])

    pub = node.create_publisher(Image, "camera/color/image_raw", qos.SENSOR_PUB)
    node.create_subscription(Detections, "detections", on_detections, qos.SENSOR_SUB)
    try:
        deadline = time.monotonic() + 30.0
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        frames = [textured_frame(i) for i in range(int(seconds * rate))]
        with server.lock:
            server.requests = 0
            server.handling.clear()
        start = time.perf_counter()
        for i, rgb in enumerate(frames):
            due = start + i / rate
            while (now := time.perf_counter()) < due:
                executor.spin_once(timeout_sec=max(0.0, due - now))
            header = Header(stamp=seconds_to_stamp(100.0 + i / rate), frame_id="camera")
            msg = numpy_to_image(rgb, "rgb8", header)
            published[i] = time.perf_counter()
            pub.publish(msg)
        drain = time.perf_counter() + server.latency + 2.0
        while time.perf_counter() < drain:
            executor.spin_once(timeout_sec=0.05)
        with server.lock:
            requests, handling = server.requests, list(server.handling)
    finally:
        proc.send_signal(2)
        proc.wait(timeout=15)
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()
    # A frame that found no request in flight waited for nothing: the quickest end-to-end
    # time less the server's is the node's own cost (conversion, encode, POST, parse, DDS).
    overhead = min(latencies) - statistics.median(handling) if latencies and handling else None
    return {"frames": len(frames), "requests": requests, "detections": out[0],
            "latency": latencies, "overhead": overhead}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="feed per latency (s)")
    parser.add_argument("--rate", type=float, default=15.0, help="camera rate (Hz)")
    parser.add_argument("--frames", type=int, default=30, help="in-process frames per latency")
    args = parser.parse_args()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ["ROS_DOMAIN_ID"] = str(10 + os.getpid() % 10)  # off the shared default
    print(f"machine: {machine()}")
    print(f"frames: {WIDTH}x{HEIGHT} rgb8, PNG, 2 boxes per reply; camera at "
          f"{args.rate:g} Hz for {args.seconds:g} s per latency")
    server = Server()
    threading.Thread(target=server.serve_forever, daemon=True).start()
    url = f"http://127.0.0.1:{server.server_port}/detect"
    print("latency | in-process detect ms (median / p95) | server's share ms | own ms || "
          "frames in | requests | detections out | e2e ms (median / p95 / min) | "
          "node's own ms (min e2e - server)")
    for latency in LATENCIES:
        server.latency = latency
        walls, shares = in_process(server, url, args.frames)
        own = [w - s for w, s in zip(walls, shares, strict=True)]
        run = as_process(server, url, args.seconds, args.rate)
        overhead = "n/a" if run["overhead"] is None else f"{1e3 * run['overhead']:.1f}"
        print(f"{latency:5.1f} s | {ms(walls)} / {ms(walls, 0.95)} | {ms(shares)} | "
              f"{ms(own)} || {run['frames']} | {run['requests']} | {run['detections']} | "
              f"{ms(run['latency'])} / {ms(run['latency'], 0.95)} / "
              f"{ms(run['latency'], 0.0)} | {overhead}", flush=True)
    server.shutdown()


if __name__ == "__main__":
    main()
