"""Process level: the installed ``base_controller`` driving a fake base played by a probe
(cmd_vel in; odom, depth and camera_info out, with command latency and velocity lag)."""

from __future__ import annotations

import itertools
import math
import os
import signal
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from conftest import ROOT, Probe, Processes, clean_exit, executable, wait_until
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from oval_interfaces.srv import ExecuteAction
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from oval_ros import qos
from oval_ros.base import Box, ControllerConfig, DiffDriveConfig, DiffDriveModel, render_depth
from oval_ros.geometry import CameraIntrinsics, base_pose_matrix, wrap_angle
from oval_ros.ros_convert import (
    intrinsics_to_camera_info,
    matrix_to_pose,
    numpy_to_image,
    stamp_to_seconds,
)

CFG = ControllerConfig()
INTR = CameraIntrinsics.from_hfov(80, 60, math.radians(79.0))
ODOM_PERIOD = 0.02
DEPTH_PERIOD = 0.1
_namespaces = itertools.count()


@pytest.fixture(autouse=True)
def private_domain() -> Iterator[int]:
    """Every test of this file on the domain it was started with (this file's own), each
    in its own namespace instead: other suites' domains stay untouched."""
    yield int(os.environ["ROS_DOMAIN_ID"])


class FakeBase:
    """A driver + depth camera on the probe: integrates cmd_vel through a latent, lagging
    base model and publishes odom (50 Hz) and depth + camera_info (10 Hz), all stamped
    with the probe's clock (the same system clock as the node's)."""

    def __init__(self, probe: Probe, ns: str, wall_x: float | None = None) -> None:
        node = probe.node
        self.node = node
        self.model = DiffDriveModel(DiffDriveConfig(latency_ticks=2, time_constant=0.08,
                                                    velocity_noise=0.03), seed=5)
        self.wall_x = wall_x
        self.odom_on = True
        self.cmd = (0.0, 0.0)
        self.cmds: list[tuple[float, float]] = []
        node.create_subscription(Twist, f"{ns}/cmd_vel", self._on_cmd, qos.COMMANDS)
        self.pub_odom = node.create_publisher(Odometry, f"{ns}/odom", qos.SENSOR_PUB)
        self.pub_depth = node.create_publisher(Image, f"{ns}/camera/depth/image_raw",
                                               qos.SENSOR_PUB)
        self.pub_info = node.create_publisher(CameraInfo, f"{ns}/camera/camera_info",
                                              qos.SENSOR_PUB)
        self._last = time.monotonic()
        node.create_timer(ODOM_PERIOD, self._tick)
        node.create_timer(DEPTH_PERIOD, self._frame)

    def _on_cmd(self, msg: Twist) -> None:
        self.cmd = (msg.linear.x, msg.angular.z)
        self.cmds.append(self.cmd)

    def _stamp(self) -> Header:
        return Header(stamp=self.node.get_clock().now().to_msg())

    def _tick(self) -> None:
        now = time.monotonic()
        self.model.step(*self.cmd, min(now - self._last, 0.1))
        self._last = now
        if not self.odom_on:
            return
        p = self.model.pose
        msg = Odometry(header=self._stamp(), child_frame_id="base_link")
        msg.header.frame_id = "odom"
        msg.pose.pose = matrix_to_pose(base_pose_matrix(p.x, p.y, p.yaw))
        msg.twist.twist.linear.x, msg.twist.twist.angular.z = self.model.vx, self.model.wz
        self.pub_odom.publish(msg)

    def _frame(self) -> None:
        header = self._stamp()
        header.frame_id = "camera_depth_optical_frame"
        boxes = []
        if self.wall_x is not None:  # a wall across the +x direction, in the base frame
            near = self.wall_x - self.model.pose.x
            boxes.append(Box((near, -5.0, -1.0), (near + 0.2, 5.0, 3.0)))
        depth = render_depth(INTR, 0.88, 0.0, boxes, max_range=5.0)
        self.pub_info.publish(intrinsics_to_camera_info(INTR, header))
        self.pub_depth.publish(numpy_to_image(depth, "32FC1", header))


@dataclass
class Rig:
    base: FakeBase
    client: Any
    steps: int  # step_count after the warm-up STOP


@pytest.fixture
def rig(processes: Processes, probe: Probe, request: pytest.FixtureRequest) -> Rig:
    """A base_controller in a fresh namespace, its fake base, and a client of its service.

    A STOP first, repeated until it succeeds (the service can be found before the odom
    subscription has matched): its answer needs odometry and a depth frame taken after it,
    so the whole chain is up before the test's own requests."""
    ns = f"/bc{os.getpid()}_{next(_namespaces)}"
    base = FakeBase(probe, ns, getattr(request, "param", None))
    processes.start([executable("base_controller"), "--ros-args", "-r", f"__ns:={ns}",
                     "--params-file", str(ROOT / "config" / "base_controller.yaml")],
                    "base_controller")
    client = probe.node.create_client(ExecuteAction, f"{ns}/base_controller/execute")
    answers = []

    def warmed_up() -> bool:
        answers.append(_call(probe, client, ExecuteAction.Request.STOP, timeout=30))
        return bool(answers[-1].success)

    assert wait_until(warmed_up, 30, lambda: probe.wait(lambda: False, 0.2)), (
        answers[-1].message, processes.log_text("base_controller"))
    warm = answers[-1]
    assert not warm.collided
    return Rig(base, client, warm.step_count)


def _yaw(pose: Any) -> float:
    q = pose.orientation
    return 2.0 * math.atan2(q.z, q.w)


def _call(probe: Probe, client: Any, action: int, timeout: float = 15.0) -> Any:
    # Only STOP may be sent twice: a move sent again would move the base twice.
    resend = 10.0 if action == ExecuteAction.Request.STOP else None
    return probe.call(client, ExecuteAction.Request(action=action), timeout, resend)


def test_turn_and_forward_end_within_tolerance(
    rig: Rig, probe: Probe, processes: Processes
) -> None:
    base, client = rig.base, rig.client
    # Invalid input first: dropped, counted and logged, never a crash.
    bad_odom = Odometry(header=Header(stamp=probe.node.get_clock().now().to_msg()))
    bad_odom.pose.pose.position.x = math.nan
    base.pub_odom.publish(bad_odom)
    header = Header(stamp=probe.node.get_clock().now().to_msg())
    rgb = numpy_to_image(np.zeros((INTR.height, INTR.width, 3), np.uint8), "rgb8", header)
    small = numpy_to_image(np.ones((10, 10), np.float32), "32FC1", header)
    base.pub_depth.publish(rgb)
    base.pub_depth.publish(small)

    def dropped() -> bool:
        log = processes.log_text("base_controller")
        return "dropped input (bad_odom)" in log and log.count("dropped input (bad_depth)") >= 1
    assert probe.wait(dropped, 10), processes.log_text("base_controller")
    yaw0 = base.model.pose.yaw
    turned = _call(probe, client, ExecuteAction.Request.TURN_LEFT)
    assert turned.success and not turned.collided, turned.message
    assert abs(wrap_angle(_yaw(turned.pose) - yaw0 - CFG.turn_step)) <= CFG.yaw_tolerance
    assert abs(wrap_angle(base.model.pose.yaw - yaw0 - CFG.turn_step)) <= CFG.yaw_tolerance
    assert turned.step_count == rig.steps + 1 and turned.camera_tilt == 0.0
    # The stamp is of a frame taken after the base came to rest, not before the turn.
    assert stamp_to_seconds(turned.stamp) > 0.0
    x0, y0 = base.model.pose.x, base.model.pose.y
    heading = base.model.pose.yaw
    moved = _call(probe, client, ExecuteAction.Request.MOVE_FORWARD)
    assert moved.success and not moved.collided, moved.message
    p = moved.pose.position
    along = (p.x - x0) * math.cos(heading) + (p.y - y0) * math.sin(heading)
    assert abs(along - CFG.forward_step) <= CFG.position_tolerance
    assert moved.step_count == rig.steps + 2
    assert stamp_to_seconds(moved.stamp) > stamp_to_seconds(turned.stamp)
    assert base.cmds[-1] == (0.0, 0.0)
    assert max(c[0] for c in base.cmds) > 0.1  # it drove, through cmd_vel
    tilt = _call(probe, client, ExecuteAction.Request.LOOK_UP)
    assert not tilt.success and "cannot tilt" in tilt.message and base.cmds[-1] == (0.0, 0.0)


@pytest.mark.parametrize("rig", [0.18 + 0.2], indirect=True)
def test_wall_inside_the_safety_distance_blocks_forward(rig: Rig, probe: Probe) -> None:
    base, client = rig.base, rig.client
    answer = _call(probe, client, ExecuteAction.Request.MOVE_FORWARD)
    assert answer.success and answer.collided, answer.message
    assert "0.20 m ahead" in answer.message
    assert base.cmds and base.cmds[-1] == (0.0, 0.0)
    assert all(vx <= 0.0 for vx, _ in base.cmds)  # never drove towards the wall
    assert base.model.pose.x == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("rig", [0.18 + 0.45], indirect=True)
def test_forward_stops_at_the_safety_distance(rig: Rig, probe: Probe) -> None:
    base, client = rig.base, rig.client
    answer = _call(probe, client, ExecuteAction.Request.MOVE_FORWARD)
    assert answer.success and answer.collided, answer.message
    gap = base.wall_x - base.model.pose.x - 0.18
    assert 0.25 < gap < 0.33, gap
    assert base.cmds[-1] == (0.0, 0.0)


def test_odometry_loss_mid_action_fails_with_zero_twist(rig: Rig, probe: Probe) -> None:
    base, client = rig.base, rig.client
    future = client.call_async(ExecuteAction.Request(action=ExecuteAction.Request.MOVE_FORWARD))
    assert probe.wait(lambda: any(vx > 0.05 for vx, _ in base.cmds), 10)
    base.odom_on = False
    lost_at = time.monotonic()
    assert probe.wait(future.done, 10)
    answer = future.result()
    assert not answer.success and "odometry" in answer.message
    assert time.monotonic() - lost_at < CFG.odom_timeout + 1.0
    assert base.cmds[-1] == (0.0, 0.0)


def test_second_request_while_busy_is_refused(rig: Rig, probe: Probe) -> None:
    base, client = rig.base, rig.client
    first = client.call_async(ExecuteAction.Request(action=ExecuteAction.Request.TURN_RIGHT))
    assert probe.wait(lambda: any(wz < -0.1 for _, wz in base.cmds), 10)
    second = _call(probe, client, ExecuteAction.Request.TURN_LEFT, timeout=5)
    assert not second.success and "busy" in second.message
    assert not first.done()  # refused at once, while the first is still running
    assert probe.wait(first.done, 15)
    assert first.result().success and first.result().step_count == rig.steps + 1


def test_shutdown_mid_action_sends_zero_twist(
    rig: Rig, probe: Probe, processes: Processes
) -> None:
    base, client = rig.base, rig.client
    client.call_async(ExecuteAction.Request(action=ExecuteAction.Request.TURN_LEFT))
    assert probe.wait(lambda: any(wz > 0.3 for _, wz in base.cmds), 10), base.cmds
    proc = processes.procs[0][0]
    proc.send_signal(signal.SIGINT)
    assert probe.wait(lambda: proc.poll() is not None, 10), processes.log_text("base_controller")
    log = processes.log_text("base_controller")
    assert clean_exit(proc.returncode, log), log
    assert probe.wait(lambda: base.cmds[-1] == (0.0, 0.0), 2.0), (base.cmds[-5:], log)
