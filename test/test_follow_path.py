"""Process level: the installed ``base_controller`` serving ``base_controller/follow_path``
on ``sim_bridge`` in cmd_vel mode (the simulator as the robot's driver, on its /clock).

One graph start for the whole story: a 1 m path through free space ARRIVED with feedback
and odometry near its end; goals in another frame or with a NaN pose rejected; a second
path mid-run preempts the first (PREEMPTED, the base keeps moving, the second ARRIVED); a
cancel mid-run leaves a zero Twist; a SIGINT to base_controller mid-path exits cleanly
with a zero Twist last.
"""

from __future__ import annotations

import math
import signal
import time
from typing import Any

import numpy as np
from action_msgs.msg import GoalStatus
from conftest import Probe, Processes, clean_exit, executable
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from oval_interfaces.action import FollowPath
from oval_interfaces.srv import SimReset
from rclpy.action import ActionClient
from std_msgs.msg import Header
from test_real_base import BASE, DRIVER, TwistSample
from test_sim_cmd_vel import WORLD_SEED, free_start

from oval_ros import qos
from oval_ros.ros_convert import points_to_path

RESULT_TIMEOUT = 60.0  # s: a bound on a hang; the drives take seconds


class Rig:
    """The probe's view of the base (cmd_vel, odom) and its follow_path client."""

    def __init__(self, probe: Probe, start: tuple[float, float, float]) -> None:
        self.probe, self.start = probe, start
        self.cmd_vel: list[TwistSample] = []
        self.odom: Odometry | None = None
        node = probe.node
        node.create_subscription(Twist, "cmd_vel", self._on_cmd, qos.COMMANDS)
        node.create_subscription(Odometry, "odom", self._on_odom, qos.SENSOR_SUB)
        self.reset_client = node.create_client(SimReset, "sim/reset")
        self.client = ActionClient(node, FollowPath, "base_controller/follow_path")
        assert probe.wait(self.client.server_is_ready, 90.0), "no follow_path server"

    def _on_cmd(self, msg: Twist) -> None:
        self.cmd_vel.append(TwistSample(time.monotonic(), msg.linear.x, msg.angular.z))

    def _on_odom(self, msg: Odometry) -> None:
        self.odom = msg

    def reset(self) -> None:
        x, y, yaw = self.start
        done = self.probe.call(self.reset_client, SimReset.Request(
            world_seed=WORLD_SEED, use_start=True, start_x=x, start_y=y, start_yaw=yaw))
        assert done.success, done.message
        assert self.probe.wait(lambda: self.travelled() < 1e-3, 10.0)

    def ahead(self, distance: float) -> tuple[float, float]:
        x, y, yaw = self.start
        return x + distance * math.cos(yaw), y + distance * math.sin(yaw)

    def travelled(self) -> float:
        """Odometry's distance from the start."""
        if self.odom is None:
            return math.inf
        p = self.odom.pose.pose.position
        return math.hypot(p.x - self.start[0], p.y - self.start[1])

    def goal(self, distance: float, frame: str = "odom") -> FollowPath.Goal:
        """A straight path from the start, ``distance`` ahead, 0.1 m between poses."""
        n = max(2, round(distance / 0.1) + 1)
        points = np.array([self.ahead(distance * i / (n - 1)) for i in range(n)])
        return FollowPath.Goal(path=points_to_path(points, Header(frame_id=frame)), spin=0.0)

    def send(self, goal: FollowPath.Goal, feedback: list[Any] | None = None) -> Any:
        sent = self.client.send_goal_async(
            goal, feedback_callback=feedback.append if feedback is not None else None)
        assert self.probe.wait(sent.done, 30.0), "no answer to the goal"
        return sent.result()

    def result(self, handle: Any) -> Any:
        future = handle.get_result_async()
        assert self.probe.wait(future.done, RESULT_TIMEOUT), "no result"
        return future.result()

    def last_twist_zero_after(self, since: float) -> bool:
        later = [s for s in self.cmd_vel if s.received > since]
        return bool(later) and (later[-1].linear, later[-1].angular) == (0.0, 0.0)


def test_follow_path_arrives_preempts_cancels_and_stops_on_sigint(
    processes: Processes, probe: Probe
) -> None:
    start = free_start()
    processes.start([executable("sim_bridge"), "--ros-args", "-p", f"world_seed:={WORLD_SEED}",
                     "-p", "width:=160", "-p", "height:=120",
                     *[a for p in DRIVER for a in ("-p", p)]], "sim")
    controller = processes.start([executable("base_controller"), "--ros-args", "-p",
                                  "use_sim_time:=true", *[a for p in BASE for a in ("-p", p)]],
                                 "base_controller")
    rig = Rig(probe, start)
    began = time.monotonic()

    # A 1 m path: feedback, ARRIVED, odometry near the end, the stamp of a frame at rest.
    rig.reset()
    feedback: list[Any] = []
    handle = rig.send(rig.goal(1.0), feedback)
    assert handle.accepted
    answer = rig.result(handle)
    logs = processes.log_text("base_controller")
    assert answer.status == GoalStatus.STATUS_SUCCEEDED, (answer.result.message, logs)
    assert answer.result.outcome == FollowPath.Result.ARRIVED
    assert feedback and max(f.feedback.speed for f in feedback) > 0.3, "the quick profile"
    assert abs(rig.travelled() - 1.0) < 0.2, rig.travelled()
    assert answer.result.distance_travelled > 0.7
    assert answer.result.stamp.sec > 0 or answer.result.stamp.nanosec > 0
    arrived = time.monotonic() - began

    # Refused at acceptance: another frame, a NaN pose.
    assert not rig.send(rig.goal(1.0, frame="map")).accepted
    bad = rig.goal(1.0)
    bad.path.poses[3].pose.position.x = math.nan
    assert not rig.send(bad).accepted
    assert "follow_path goal rejected" in processes.log_text("base_controller")

    # Preemption mid-run: the first ends PREEMPTED, the base never stops, the second
    # ARRIVED at its own end.
    rig.reset()
    first = rig.send(rig.goal(1.0))
    assert probe.wait(lambda: rig.travelled() > 0.25, 30.0)
    switched = time.monotonic()
    second = rig.send(rig.goal(0.7))
    assert second.accepted
    old = rig.result(first)
    assert old.result.outcome == FollowPath.Result.PREEMPTED, old.result.message
    assert old.status == GoalStatus.STATUS_ABORTED
    new = rig.result(second)
    assert new.result.outcome == FollowPath.Result.ARRIVED, new.result.message
    assert abs(rig.travelled() - 0.7) < 0.2, rig.travelled()
    around = [s.linear for s in rig.cmd_vel if switched - 0.3 < s.received < switched + 0.3]
    assert around and min(around) > 0.0, around

    # Cancel mid-run: CANCELED and a zero Twist last.
    rig.reset()
    running = rig.send(rig.goal(1.0))
    assert probe.wait(lambda: rig.travelled() > 0.2, 30.0)
    canceled_at = time.monotonic()
    cancel = running.cancel_goal_async()
    assert probe.wait(cancel.done, 10.0)
    gone = rig.result(running)
    assert gone.status == GoalStatus.STATUS_CANCELED
    assert gone.result.outcome == FollowPath.Result.CANCELED
    assert probe.wait(lambda: rig.last_twist_zero_after(canceled_at), 5.0)
    assert rig.travelled() < 0.9

    # SIGINT to base_controller mid-path: a clean exit, and the last Twist is zero.
    rig.reset()
    rig.send(rig.goal(1.0))
    assert probe.wait(lambda: rig.travelled() > 0.2, 30.0)
    interrupted = time.monotonic()
    controller.send_signal(signal.SIGINT)
    assert probe.wait(lambda: controller.poll() is not None, 30.0), "base_controller exit"
    assert clean_exit(controller.returncode, processes.log_text("base_controller"))
    assert probe.wait(lambda: rig.last_twist_zero_after(interrupted), 5.0)
    print(f"\nfirst 1 m path ARRIVED after {arrived:.1f} s; whole test "
          f"{time.monotonic() - began:.0f} s (start-up excluded)")
