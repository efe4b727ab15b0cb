"""Process level: sim_bridge in cmd_vel mode driven like a robot base (cmd_vel in, odom out)."""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass

import pytest
from conftest import Probe, Processes, executable
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from oval_interfaces.srv import ExecuteAction, SimReset
from sensor_msgs.msg import Image

from oval_ros import qos
from oval_ros.ros_convert import stamp_to_ns
from sim_bridge.session import default_start
from sim_bridge.simulator import SimConfig, Simulator
from sim_bridge.world_generator import generate_world

WORLD_SEED = 4
CAMERA_RATE = 5.0
TIMEOUT = 0.5  # cmd_vel_timeout of the node under test


@dataclass(frozen=True)
class OdomSample:
    stamp_ns: int
    x: float
    y: float
    yaw: float
    linear: float
    angular: float
    received: float  # monotonic wall clock of the probe


def free_start() -> tuple[float, float, float]:
    """The world's seeded start, turned (30 deg steps) until 1 m ahead is free: evaluator-side
    ground truth, so the drive below is not blocked by chance."""
    world = generate_world(WORLD_SEED)
    x, y, yaw = default_start(world, 0, WORLD_SEED)
    with Simulator(world, SimConfig(width=64, height=48)) as sim:
        for k in range(12):
            heading = yaw + k * math.radians(30.0)
            dx, dy = math.cos(heading), math.sin(heading)
            if sim.first_blocked(x, y, dx, dy, 0, 10) is None:
                return x, y, heading
    raise AssertionError("no free heading at the seeded start")


def twist(linear: float, angular: float = 0.0) -> Twist:
    msg = Twist()
    msg.linear.x, msg.angular.z = linear, angular
    return msg


def publish_for(probe: Probe, pub: object, linear: float, seconds: float) -> float:
    """Publish ``linear`` at 20 Hz for ``seconds`` of wall clock, spinning in between; returns
    the monotonic time of the last command."""
    end = time.monotonic() + seconds
    state = {"next": time.monotonic(), "last": 0.0}

    def finished() -> bool:
        now = time.monotonic()
        if now >= end:
            return True
        if now >= state["next"]:
            pub.publish(twist(linear))  # type: ignore[attr-defined]
            state["next"] += 0.05
            state["last"] = now
        return False

    probe.wait(finished, seconds + 10.0)
    return state["last"]


def test_cmd_vel_drives_odom_and_the_camera_streams(processes: Processes, probe: Probe) -> None:
    start = free_start()
    sim = processes.start([executable("sim_bridge"), "--ros-args", "-p",
                           f"world_seed:={WORLD_SEED}", "-p", "mode:=cmd_vel", "-p",
                           f"camera_rate:={CAMERA_RATE}", "-p",
                           f"cmd_vel_timeout:={TIMEOUT}"], "sim")
    odom: list[OdomSample] = []
    frames: list[tuple[int, float]] = []
    depth_stamps: set[int] = set()
    frame_ids: set[tuple[str, str]] = set()

    def on_odom(m: Odometry) -> None:
        q = m.pose.pose.orientation
        frame_ids.add((m.header.frame_id, m.child_frame_id))
        odom.append(OdomSample(stamp_to_ns(m.header.stamp), m.pose.pose.position.x,
                               m.pose.pose.position.y, 2.0 * math.atan2(q.z, q.w),
                               m.twist.twist.linear.x, m.twist.twist.angular.z,
                               time.monotonic()))

    def on_rgb(m: Image) -> None:
        frames.append((stamp_to_ns(m.header.stamp), time.monotonic()))

    def on_depth(m: Image) -> None:
        depth_stamps.add(stamp_to_ns(m.header.stamp))

    probe.node.create_subscription(Odometry, "odom", on_odom, qos.SENSOR_SUB_RELIABLE)
    probe.node.create_subscription(Image, "camera/color/image_raw", on_rgb,
                                   qos.SENSOR_SUB_RELIABLE)
    probe.node.create_subscription(Image, "camera/depth/image_raw", on_depth,
                                   qos.SENSOR_SUB_RELIABLE)
    cmd = probe.node.create_publisher(Twist, "cmd_vel", qos.COMMANDS)
    reset = probe.node.create_client(SimReset, "sim/reset")
    step = probe.node.create_client(ExecuteAction, "sim/step")

    # sim/step is refused in this mode, with the reason
    forward = ExecuteAction.Request(action=ExecuteAction.Request.MOVE_FORWARD)
    refused = probe.call(step, forward, 60)
    assert not refused.success and "cmd_vel mode" in refused.message, refused.message

    def reset_to_start() -> int:
        done = probe.call(reset, SimReset.Request(world_seed=WORLD_SEED, use_start=True,
                                                  start_x=start[0], start_y=start[1],
                                                  start_yaw=start[2]))
        assert done.success, done.message
        reset_ns = stamp_to_ns(done.stamp)
        assert probe.wait(lambda: bool(odom) and odom[-1].stamp_ns > reset_ns, 10)
        return reset_ns

    def at_start(s: OdomSample) -> bool:
        return math.hypot(s.x - start[0], s.y - start[1]) < 1e-6

    reset_ns = reset_to_start()
    assert probe.wait(lambda: probe.node.count_subscribers("cmd_vel") > 0, 10)
    still = odom[-1]
    assert at_start(still) and still.linear == 0.0
    assert frame_ids == {("odom", "base_link")}

    # 1) 0.2 m/s for 1 s, then a zero command: ~0.2 m straight along the heading
    begin = time.monotonic()
    publish_for(probe, cmd, 0.2, 1.0)
    publish_for(probe, cmd, 0.0, 0.3)
    assert probe.wait(lambda: odom[-1].linear == 0.0, 5)
    halted = len(odom)
    assert probe.wait(lambda: len(odom) > halted + 15, 5)  # ~0.3 s of odom at 50 Hz
    end = odom[-1]
    assert all((s.x, s.y) == (end.x, end.y) for s in odom[halted:])  # the stop holds
    dx, dy = end.x - start[0], end.y - start[1]
    along = dx * math.cos(start[2]) + dy * math.sin(start[2])
    across = -dx * math.sin(start[2]) + dy * math.cos(start[2])
    assert along == pytest.approx(0.2, abs=0.06) and abs(across) < 1e-6
    assert abs(math.remainder(end.yaw - start[2], 2 * math.pi)) < 1e-6
    # the distance is the commanded speed times the sim time it was driven
    moving = [s for s in odom if s.stamp_ns > reset_ns and s.linear > 0.0]
    assert {s.linear for s in moving} == {0.2}
    before_motion = max(s.stamp_ns for s in odom if s.stamp_ns < moving[0].stamp_ns)
    driven_s = (moving[-1].stamp_ns - before_motion) * 1e-9
    assert along == pytest.approx(0.2 * driven_s, abs=0.2 * 0.02 * 2)
    # odom: strictly increasing stamps at about 50 Hz
    stamps = [s.stamp_ns for s in odom]
    assert all(b > a for a, b in itertools.pairwise(stamps))
    recent = [s for s in odom if s.received >= begin]
    wall = recent[-1].received - recent[0].received
    assert len(recent) / wall > 30.0, f"{len(recent)} odom messages in {wall:.2f} s"

    # camera frames kept coming during the drive, at about camera_rate, stamps increasing
    during = [f for f in frames if f[1] >= begin]
    span = during[-1][1] - during[0][1]
    assert span > 1.0 and 0.5 * CAMERA_RATE < (len(during) - 1) / span < 1.5 * CAMERA_RATE
    frame_stamps = [f[0] for f in frames]
    assert all(b > a for a, b in itertools.pairwise(frame_stamps))
    assert len(set(frame_stamps[-5:]) & depth_stamps) >= 4  # one stamp across a frame

    # 2) the watchdog: commands stop without a zero command and the robot halts by itself
    last = publish_for(probe, cmd, 0.2, 0.2)
    assert probe.wait(lambda: odom[-1].linear > 0.0, 5)
    assert probe.wait(lambda: odom[-1].linear == 0.0, 5)
    halted_after = odom[-1].received - last
    assert TIMEOUT * 0.5 < halted_after < TIMEOUT + 1.0, halted_after
    stopped = len(odom)
    assert probe.wait(lambda: len(odom) > stopped + 15, 5)
    assert all((s.x, s.y) == (odom[stopped].x, odom[stopped].y) for s in odom[stopped:])

    # non-finite commands are refused (logged, counted), and the robot stays put
    held = len(odom) - 1
    publish_for(probe, cmd, math.nan, 0.3)
    assert all((s.x, s.y, s.linear) == (odom[held].x, odom[held].y, 0.0) for s in odom[held:])
    assert "dropped input (cmd_vel)" in processes.log_text("sim")

    # 3) sim/reset zeroes the velocity: a still-fresh command does not move the robot on
    publish_for(probe, cmd, 0.2, 0.3)
    assert odom[-1].linear > 0.0
    reset_ns = reset_to_start()
    after = len(odom) - 1
    assert probe.wait(lambda: len(odom) > after + 20, 5)  # past the watchdog's remainder
    assert all(at_start(s) and s.linear == 0.0 for s in odom[after:])
    assert sim.poll() is None


def test_an_unknown_mode_is_refused(processes: Processes) -> None:
    bad = processes.start([executable("sim_bridge"), "--ros-args", "-p", "mode:=teleport",
                           "-p", "load_on_start:=false"], "bad_mode")
    assert bad.wait(timeout=60) != 0
    assert "mode must be 'stepped' or 'cmd_vel'" in processes.log_text("bad_mode")
