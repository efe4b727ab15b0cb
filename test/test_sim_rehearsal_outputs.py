"""Process level: sim_bridge with ``outputs:=drivers`` publishes only what a real robot's
drivers publish (colour and depth on their own stamps, colour delayed), and
``sim_detection_server`` answers the HTTP detection contract from those frames."""

from __future__ import annotations

import base64
import io
import json
import socket
import statistics
import time
import urllib.error
import urllib.request
from typing import Any

import numpy as np
from conftest import Probe, Processes, clean_exit, executable
from nav_msgs.msg import Odometry
from oval_interfaces.msg import SegmentationClasses
from PIL import Image as PilImage
from sensor_msgs.msg import CameraInfo, Image

from oval_ros import qos
from oval_ros.ros_convert import color_to_rgb, depth_to_metres, image_to_numpy, stamp_to_ns
from sim_bridge.detection_server import LabelInput, detections_json, instance_table, label_frame
from sim_bridge.labeller import AutoLabeller, LabellerConfig, load_vocabulary

WORLD_SEED = 4
OFFSET_NS = -15_000_000  # color_exposure_offset
DELAY = 0.2  # color_delay (s)
SEED, NOISE = 5, 5.0  # the server's labeller: every wall and floor region gets a junk label
PRIVILEGED = {"/camera/pose", "/pose", "/camera/segmentation/image_raw",
              "/sim/segmentation_classes"}
DRIVERS = {"/camera/color/image_raw", "/camera/depth/image_raw", "/camera/camera_info",
           "/odom", "/clock"}
EVALUATION = {"/evaluation/segmentation/image_raw", "/evaluation/segmentation_classes"}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def post(port: int, rgb: np.ndarray) -> tuple[int, Any]:
    """POST one image as PNG; (status, parsed JSON body), status 0 when nothing answers."""
    buf = io.BytesIO()
    PilImage.fromarray(rgb).save(buf, format="PNG")
    data = json.dumps({"image": {"format": "png", "data": base64.b64encode(buf.getvalue())
                                 .decode()}, "width": int(rgb.shape[1]),
                       "height": int(rgb.shape[0]), "prompts": ["cup", "sofa"]}).encode()
    req = urllib.request.Request(f"http://127.0.0.1:{port}/detect", data=data, method="POST",
                                 headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=10.0) as answer:
            return int(answer.status), json.loads(answer.read())
    except urllib.error.HTTPError as err:
        return int(err.code), json.loads(err.read())
    except (urllib.error.URLError, ConnectionError):
        return 0, None


def test_drivers_outputs_and_the_detection_server(processes: Processes, probe: Probe) -> None:
    port = free_port()
    sim = processes.start([executable("sim_bridge"), "--ros-args", "-p",
                           f"world_seed:={WORLD_SEED}", "-p", "mode:=cmd_vel", "-p",
                           "outputs:=drivers", "-p", f"color_exposure_offset:={OFFSET_NS * 1e-9}",
                           "-p", f"color_delay:={DELAY}"], "sim")
    server = processes.start([executable("sim_detection_server"), "--ros-args", "-p",
                              f"port:={port}", "-p", f"seed:={SEED}", "-p",
                              f"noise_scale:={NOISE}", "-p", "reliable_sensors:=true"], "server")
    color: list[tuple[int, float, Image]] = []
    depth: dict[int, tuple[float, Image]] = {}
    seg: dict[int, Image] = {}
    info: set[int] = set()
    odom: list[int] = []
    classes: list[SegmentationClasses] = []
    node = probe.node
    reliable = qos.SENSOR_SUB_RELIABLE
    def on_color(m: Image) -> None:
        color.append((stamp_to_ns(m.header.stamp), time.monotonic(), m))

    def on_depth(m: Image) -> None:
        depth[stamp_to_ns(m.header.stamp)] = (time.monotonic(), m)

    def on_seg(m: Image) -> None:
        seg[stamp_to_ns(m.header.stamp)] = m

    def on_info(m: CameraInfo) -> None:
        info.add(stamp_to_ns(m.header.stamp))

    def on_odom(m: Odometry) -> None:
        odom.append(stamp_to_ns(m.header.stamp))

    node.create_subscription(Image, "camera/color/image_raw", on_color, reliable)
    node.create_subscription(Image, "camera/depth/image_raw", on_depth, reliable)
    node.create_subscription(Image, "evaluation/segmentation/image_raw", on_seg, reliable)
    node.create_subscription(CameraInfo, "camera/camera_info", on_info, reliable)
    node.create_subscription(Odometry, "odom", on_odom, reliable)
    node.create_subscription(SegmentationClasses, "evaluation/segmentation_classes",
                             classes.append, qos.LATCHED)

    assert probe.wait(lambda: len(color) >= 4 and len(depth) >= 4 and bool(info)
                      and len(odom) >= 20 and bool(classes), 90), processes.log_text("sim")

    # only the drivers' topics (and the evaluator's ground truth) from sim_bridge
    published = {name for name, _ in node.get_publisher_names_and_types_by_node("sim_bridge",
                                                                                 "/")}
    assert DRIVERS | EVALUATION <= published and not published & PRIVILEGED, published
    assert not {name for name, _ in node.get_topic_names_and_types()} & PRIVILEGED

    # colour stamped exposure-offset from its depth frame, never on a depth stamp, and
    # received about color_delay after it (sim time keeps pace with the wall clock)
    color_stamps = {stamp for stamp, _, _ in color}
    assert not color_stamps & set(depth) and not color_stamps & set(odom)
    # (frames sent before the probe matched arrive together, from the publishers' history)
    live = time.monotonic()

    def live_pairs() -> list[tuple[int, float]]:
        return [(stamp, rx) for stamp, rx, _ in color
                if stamp - OFFSET_NS in depth and depth[stamp - OFFSET_NS][0] > live]

    assert probe.wait(lambda: len(live_pairs()) >= 3, 30), (sorted(color_stamps), sorted(depth))
    lags = [rx - depth[stamp - OFFSET_NS][0] for stamp, rx in live_pairs()]
    assert statistics.median(lags) > 0.5 * DELAY, lags
    # camera_info carries the depth's stamp, the ground truth the colour's
    assert all(stamp - OFFSET_NS in info and stamp in seg for stamp, _ in live_pairs())

    # the server answers one of those frames with the labeller's detections
    frame = color[-1][2]
    rgb = color_to_rgb(frame)
    status, reply = 0, None
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline and status != 200:
        status, reply = post(port, rgb)
        probe.spin_once()
    assert status == 200 and reply is not None, (status, reply, processes.log_text("server"))
    detections = reply["detections"]
    assert detections, reply
    height, width = rgb.shape[:2]
    for d in detections:
        x0, y0, x1, y1 = d["box"]
        assert 0 <= x0 < x1 <= width and 0 <= y0 < y1 <= height, d
        assert 0.0 <= d["score"] <= 1.0 and isinstance(d["label"], str) and d["label"], d
    # exactly what the labeller gives one of the frames with these pixels (a robot standing
    # still sends the same image every frame; the server keeps the newest, which the probe
    # has too once two more frames have come)
    received = len(color)
    assert probe.wait(lambda: len(color) >= received + 2, 30)
    vocab = load_vocabulary()
    instances, _, _ = instance_table(classes[-1].ids, classes[-1].categories,
                                     classes[-1].color_names, vocab)
    labeller = AutoLabeller(vocab, LabellerConfig(noise_scale=NOISE), SEED)
    same = [stamp for stamp, _, m in color if np.array_equal(color_to_rgb(m), rgb)
            and stamp in seg and stamp - OFFSET_NS in depth]
    expected = {detections_json(label_frame(labeller, LabelInput(
        stamp, image_to_numpy(seg[stamp], ("32SC1",)).astype(np.int32),
        depth_to_metres(depth[stamp - OFFSET_NS][1]), instances))) for stamp in same}
    assert reply in [json.loads(e) for e in expected], (reply, len(same))

    # an image the simulator never rendered: 404 with a JSON error
    noise = np.random.default_rng(0).integers(0, 256, rgb.shape, dtype=np.uint8)
    status, reply = post(port, noise)
    assert status == 404 and "error" in reply, (status, reply)
    assert sim.poll() is None and server.poll() is None
    # Ctrl-C stops the HTTP server with the node
    codes = processes.stop_all()
    assert clean_exit(codes["server"], processes.log_text("server")), processes.log_text("server")


def test_drivers_outputs_refuse_what_would_leak_or_share_stamps(processes: Processes) -> None:
    cases = {
        "stepped": (["-p", "outputs:=drivers"], "outputs 'drivers' needs mode 'cmd_vel'"),
        "on_tick": (["-p", "mode:=cmd_vel", "-p", "outputs:=drivers", "-p",
                     "color_exposure_offset:=-0.04"], "must not be a multiple of the physics"),
        "unknown": (["-p", "outputs:=everything"], "outputs must be 'simulator' or 'drivers'"),
    }
    for name, (params, _) in cases.items():
        processes.start([executable("sim_bridge"), "--ros-args", "-p", "load_on_start:=false",
                         *params], name)
    for proc, _ in processes.procs:
        assert proc.wait(timeout=60) != 0
    for name, (_, words) in cases.items():
        assert words in processes.log_text(name), processes.log_text(name)
