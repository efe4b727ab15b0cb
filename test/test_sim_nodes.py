"""Topic level: sim_bridge and auto_labeller as processes, driven like a user would."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from conftest import Probe, Processes, executable
from geometry_msgs.msg import PoseStamped
from oval_interfaces.msg import Detections
from oval_interfaces.srv import EvaluateStop, ExecuteAction, SimReset
from sensor_msgs.msg import CameraInfo, Image

from oval_ros import qos
from oval_ros.ros_convert import image_to_numpy, stamp_to_ns


@pytest.fixture
def sim_graph(processes: Processes) -> Processes:
    processes.start([executable("sim_bridge"), "--ros-args", "-p", "world_seed:=4"], "sim")
    processes.start([executable("auto_labeller"), "--ros-args", "-p", "reliable_sensors:=true"],
                    "labeller")
    return processes


def latest(
    probe: Probe, cls: type, topic: str, profile: Any = qos.SENSOR_SUB_RELIABLE
) -> list[Any]:
    box: list[Any] = []
    probe.node.create_subscription(cls, topic, box.append, profile)
    return box


def test_step_publishes_consistent_frames(sim_graph: Processes, probe: Probe) -> None:
    rgb = latest(probe, Image, "camera/color/image_raw")
    depth = latest(probe, Image, "camera/depth/image_raw")
    info = latest(probe, CameraInfo, "camera/camera_info")
    pose = latest(probe, PoseStamped, "pose")
    dets = latest(probe, Detections, "detections")
    step = probe.node.create_client(ExecuteAction, "sim/step")
    # The labeller is up and subscribed before any frame we look at is published.
    def labeller_up() -> bool:
        return (probe.node.count_publishers("detections") > 0
                and probe.node.count_subscribers("camera/segmentation/image_raw") > 0)
    assert probe.wait(labeller_up, 90)

    first = probe.call(step, ExecuteAction.Request(action=ExecuteAction.Request.STOP), timeout=60)
    assert first.success
    x0, y0 = first.pose.position.x, first.pose.position.y
    # Turn until forward is free, then move: the pose must advance by 0.25 m.
    for _ in range(12):
        moved = probe.call(step, ExecuteAction.Request(action=ExecuteAction.Request.MOVE_FORWARD),
                           resend=None)
        if not moved.collided:
            break
        probe.call(step, ExecuteAction.Request(action=ExecuteAction.Request.TURN_LEFT),
                   resend=None)
    assert not moved.collided
    x1, y1 = moved.pose.position.x, moved.pose.position.y
    turned = probe.call(step, ExecuteAction.Request(action=ExecuteAction.Request.TURN_LEFT),
                        resend=None)
    assert turned.success and turned.step_count == moved.step_count + 1
    assert (turned.pose.position.x, turned.pose.position.y) == (x1, y1)
    yaw = lambda q: 2 * math.atan2(q.z, q.w)  # noqa: E731
    dyaw = (yaw(turned.pose.orientation) - yaw(moved.pose.orientation)) % (2 * math.pi)
    assert dyaw == pytest.approx(math.radians(30), abs=1e-6)
    assert math.hypot(x1 - x0, y1 - y0) in (pytest.approx(0.25), pytest.approx(0.0))

    def frame_of_last_step() -> bool:
        want = None if not pose else stamp_to_ns(pose[-1].header.stamp)
        return bool(want and rgb and depth and info and dets) and all(
            stamp_to_ns(m[-1].header.stamp) == want for m in (rgb, depth, info, dets)
        ) and pose[-1].pose.position.x == pytest.approx(x1)
    assert probe.wait(frame_of_last_step, 90), sim_graph.log_text("labeller")
    assert rgb[-1].encoding == "rgb8" and depth[-1].encoding == "32FC1"
    assert (rgb[-1].width, rgb[-1].height) == (320, 240) == (info[-1].width, info[-1].height)
    d = image_to_numpy(depth[-1])
    finite = d[np.isfinite(d)]
    assert finite.size > 0 and finite.min() >= 0.5 and finite.max() <= 5.0
    assert pose[-1].header.frame_id == "map"
    assert rgb[-1].header.frame_id == "camera_color_optical_frame"
    for det in dets[-1].detections:
        b = det.box
        assert 0 <= b.x_offset and b.x_offset + b.width <= 320 and b.y_offset + b.height <= 240
        assert 0.0 <= det.score <= 1.0 and det.label


def test_bad_requests_are_refused_without_state_change(
    sim_graph: Processes, probe: Probe
) -> None:
    step = probe.node.create_client(ExecuteAction, "sim/step")
    reset = probe.node.create_client(SimReset, "sim/reset")
    before = probe.call(step, ExecuteAction.Request(action=ExecuteAction.Request.STOP), timeout=60)
    bad = probe.call(step, ExecuteAction.Request(action=77))
    assert not bad.success and "unknown action" in bad.message
    refused = probe.call(reset, SimReset.Request(episode_file="/nonexistent.json",
                                                 episode_id="x"))
    assert not refused.success and "does not exist" in refused.message
    in_wall = probe.call(reset, SimReset.Request(world_seed=4, use_start=True,
                                                 start_x=-50.0, start_y=0.0))
    assert not in_wall.success
    after = probe.call(step, ExecuteAction.Request(action=ExecuteAction.Request.STOP))
    assert after.pose == before.pose and after.step_count == before.step_count + 1
    evaluate = probe.node.create_client(EvaluateStop, "evaluation/evaluate_stop")
    unknown = probe.call(evaluate, EvaluateStop.Request(category="spaceship"))
    assert not unknown.success
    assert sim_graph.procs[0][0].poll() is None


def test_step_before_reset_and_absurd_resolution_are_refused(
    processes: Processes, probe: Probe
) -> None:
    processes.start([executable("sim_bridge"), "--ros-args", "-p", "load_on_start:=false"],
                    "idle_sim")
    step = probe.node.create_client(ExecuteAction, "sim/step")
    forward = ExecuteAction.Request(action=ExecuteAction.Request.MOVE_FORWARD)
    refused = probe.call(step, forward, 60)
    assert not refused.success and "reset" in refused.message
    reset = probe.node.create_client(SimReset, "sim/reset")
    assert probe.call(reset, SimReset.Request(world_seed=4)).success
    assert probe.call(step, ExecuteAction.Request(action=ExecuteAction.Request.TURN_LEFT),
                      resend=None).success
    absurd = processes.start([executable("sim_bridge"), "--ros-args", "-p", "width:=100000"],
                             "absurd_sim")
    assert absurd.wait(timeout=60) != 0
    assert "width" in processes.log_text("absurd_sim")
