"""The whole graph on a velocity-driven base: sim_bridge as a robot driver (mode:=cmd_vel,
cmd_vel in, odom and camera streams out at fixed rates), the base_controller executing the
navigation node's discrete actions closed-loop, goals through the FindObject action.

Six installed executables as processes, as a real robot would run them (the simulator
playing the driver); the mission's client is the evaluator (``evaluation/evaluate_stop``,
ground truth). In the suite: the mission's first goal must be reached, then a Ctrl-C to
``oval_goal`` mid-goal must cancel the next and leave the base standing (1-3 minutes on a
loaded 2-core machine). With OVAL_SLOW_TESTS=1 also two goals as one lifelong group (cup
then sofa: 2.5-6 minutes there). The speed limits are a quick robot's; every node runs on
sim_bridge's ``/clock`` (``use_sim_time``), the clock of its stamps.
Also: ``config/real_robot.yaml`` sets only parameters its nodes declare.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml
from action_msgs.msg import GoalStatus
from conftest import ROOT, Probe, Processes, clean_exit, executable, flatten
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from oval_interfaces.action import FindObject
from oval_interfaces.msg import NavigationStatus
from oval_interfaces.srv import EvaluateStop
from rcl_interfaces.srv import GetParameters, ListParameters
from rclpy.action import ActionClient
from rclpy.parameter import parameter_value_to_python

from oval_ros import qos
from oval_ros.mission.client import MissionClient, MissionError
from oval_ros.mission.graphs import NodeSpec, real_robot_graph, with_parameters

WORLD_SEED = 4  # the default mission's world (oval_ros/mission/cli.py)
GOALS = ("cup", "sofa")  # of the mission's goals; both succeed in its stepped-mode run
MAX_STEPS = 300
CAMERA_RATE = 5.0  # Hz: every frame goes through labeller, mapping and memory
# A quick robot (benchmarks/bench_base.py, profile "fast": about 1 s per 30 deg turn or
# 0.25 m step, camera period included, on this machine); the driver's limits sit above the
# controller's. Gains stay moderate: with approach_gain 10 at 50 Hz, one action of a
# whole-graph run on a loaded machine (load average 12) ran past action_timeout.
SPEED = ["robot.limits.max_linear_speed:=0.8", "robot.limits.max_angular_speed:=3.0",
         "robot.limits.linear_accel:=4.0", "robot.limits.angular_accel:=15.0",
         "approach_gain:=5.0", "control_rate:=25.0"]
# The safety corridor made to fit the agent (measured with the shipped values: 15 of 42
# forward moves refused, "obstacle 0.00 m ahead"; the cup missed in 3 of 6 runs, 271 steps
# when found late; with these: 1 of 48 refused, cup 68 and sofa 66 steps):
# - a blocked forward move makes the agent mark an obstacle 0.25 m ahead of the robot
#   centre, so a base stopping further than 0.25 - radius = 0.07 m short marks free space
#   and walls its own way in: safety_distance 0.05;
# - the planner keeps the centre robot.radius (0.18) from obstacles, so a corridor wider
#   than the robot refuses the paths it plans: lateral_margin 0;
# - nearer than robot.sensor.depth_min the camera reports -inf, which the corridor counts as an
#   obstacle at the nearest corridor point of the ray up to near_range: with the
#   simulator's 0.5 m that is "gap 0" beside any wall; a 0.1 m minimum range, like an
#   RGB-D camera's, leaves real gaps.
SAFETY = ["safety_distance:=0.05", "lateral_margin:=0.0", "near_range:=0.1"]
BASE = [*SPEED, *SAFETY]
DRIVER = ["mode:=cmd_vel", f"camera_rate:={CAMERA_RATE}", "max_linear:=1.0",
          "max_angular:=3.5", "robot.sensor.depth_min:=0.1"]
GROUP = f"world{WORLD_SEED}-floor0"
GOAL_TIMEOUT = 600.0  # s: a bound on a hang; max_steps bounds the goal
REST_SPEED = 1e-6  # m/s, rad/s: odometry's twist at rest (the driver reports it exactly)


def start_graph(processes: Processes, db: Path, motion_mode: str = "discrete") -> None:
    common = ["use_sim_time:=true"]
    reliable = [*common, "reliable_sensors:=true"]
    params = {
        "sim_bridge": [*DRIVER, f"world_seed:={WORLD_SEED}", "width:=160", "height:=120",
                       "load_on_start:=false"],
        "auto_labeller": reliable,
        "mapping": reliable,
        "memory": [*reliable, f"db_path:={db}"],
        "base_controller": [*common, *BASE],
        "navigation": [*reliable, f"max_steps:={MAX_STEPS}", "verify_look_down:=false",
                       "action_service:=base_controller/execute",
                       f"motion_mode:={motion_mode}"],
    }
    for name, extra in params.items():
        cmd = [executable(name), "--ros-args"]
        for assignment in extra:
            cmd += ["-p", assignment]
        processes.start(cmd, name)


@dataclass(frozen=True)
class TwistSample:
    received: float  # monotonic wall clock of the probe
    linear: float
    angular: float


class Base:
    """What the robot's driver sees (cmd_vel) and says (odom), on the mission's node."""

    def __init__(self, mission: MissionClient) -> None:
        self.cmd_vel: list[TwistSample] = []
        self.odom: list[Odometry] = []
        mission.node.create_subscription(Twist, "cmd_vel", self._on_cmd, qos.COMMANDS)
        mission.node.create_subscription(Odometry, "odom", self._on_odom, qos.SENSOR_SUB)

    def _on_cmd(self, msg: Twist) -> None:
        self.cmd_vel.append(TwistSample(time.monotonic(), msg.linear.x, msg.angular.z))

    def _on_odom(self, msg: Odometry) -> None:
        self.odom = [*self.odom[-49:], msg]  # one second at 50 Hz

    def at_rest(self) -> bool:
        """The last second of odometry reports zero velocity and one pose."""
        if len(self.odom) < 40:
            return False
        first, last = self.odom[0].pose.pose.position, self.odom[-1].pose.pose.position
        still = math.hypot(last.x - first.x, last.y - first.y) < 1e-6
        return still and all(abs(m.twist.twist.linear.x) < REST_SPEED
                             and abs(m.twist.twist.angular.z) < REST_SPEED for m in self.odom)


class Goals:
    """FindObject goals through the action, spun by the mission's executor."""

    def __init__(self, mission: MissionClient) -> None:
        self.mission = mission
        self.client = ActionClient(mission.node, FindObject, "navigation/find_object")
        mission.wait(self.client.server_is_ready, 30.0, "the find_object action server")

    def run(self, goal: str, group: str, timeout: float) -> tuple[int, Any, list[Any]]:
        """Send ``goal`` and wait for its end: (status, FindObject.Result, feedback)."""
        feedback: list[Any] = []
        sent = self.client.send_goal_async(FindObject.Goal(goal=goal, group=group),
                                           feedback_callback=feedback.append)
        self.mission.wait(sent.done, 30.0, f"an answer to goal {goal!r}")
        handle = sent.result()
        assert handle.accepted, goal
        result = handle.get_result_async()
        self.mission.wait(result.done, timeout, f"the result of goal {goal!r}")
        answer = result.result()
        return answer.status, answer.result, feedback


@pytest.fixture
def mission(processes: Processes, tmp_path: Path,
            request: pytest.FixtureRequest) -> Iterator[MissionClient]:
    """The graph started, in the navigation's motion mode of an indirect parameter."""
    start_graph(processes, tmp_path / "memory.sqlite", getattr(request, "param", "discrete"))
    client = MissionClient()
    client.wait_ready(90.0)
    yield client
    client.close()


def evaluate(mission: MissionClient, category: str) -> EvaluateStop.Response:
    answer = mission.call(mission.evaluate, EvaluateStop.Request(category=category))
    assert answer.success, answer.message
    return answer


def last_status(mission: MissionClient, goal: str) -> NavigationStatus:
    def done() -> bool:
        return bool(mission.status) and mission.status[-1].goal == goal and (
            mission.status[-1].state == NavigationStatus.STATE_DONE)
    mission.wait(done, 30.0, f"the final status of {goal!r}")
    return mission.status[-1]


def stop_base_controller(processes: Processes) -> None:
    """SIGINT the base_controller while /clock still runs, and it exits cleanly. (Run on
    sim time, it cannot see a SIGINT once sim_bridge has stopped: its timers wait for
    /clock; processes.stop_all() stops every node at once.)"""
    proc = next(p for p, log in processes.procs if log.stem == "base_controller")
    proc.send_signal(signal.SIGINT)
    code = proc.wait(timeout=30)
    assert clean_exit(code, processes.log_text("base_controller")), tail(processes,
                                                                          "base_controller")


def tail(processes: Processes, name: str, lines: int = 12) -> str:
    return "\n".join(processes.log_text(name).splitlines()[-lines:])


def reach(mission: MissionClient, processes: Processes, goals: Goals, goal: str) -> str:
    """Run ``goal`` through the action; assert it was reached (the result says stopped and
    the evaluator says success). Returns a line of figures."""
    t0 = time.monotonic()
    shortest = evaluate(mission, goal).geodesic_distance
    try:
        status, result, feedback = goals.run(goal, GROUP, GOAL_TIMEOUT)
    except MissionError:
        last = mission.status[-1] if mission.status else None
        pytest.fail(f"{goal!r} did not end; last status {last}\n"
                    f"{tail(processes, 'navigation')}\n{tail(processes, 'base_controller')}")
    after = evaluate(mission, goal)
    line = (f"{goal}: {result.outcome}, {result.steps} steps, {after.path_length:.2f} m "
            f"travelled (shortest {shortest:.2f} m), memory used {result.memory_used}, "
            f"{time.monotonic() - t0:.0f} s")
    logs = f"{line}; {result.message}\n{tail(processes, 'navigation')}\n" + tail(
        processes, "base_controller")
    assert result.outcome == "stopped" and result.stopped, logs
    assert status == GoalStatus.STATUS_SUCCEEDED, logs
    assert after.within_success_distance, f"the evaluator says: not there. {logs}"
    assert 0 < result.steps <= MAX_STEPS and feedback, logs
    assert after.path_length > 0.2, f"the base drove there. {logs}"
    return line


def reach_all(mission: MissionClient, processes: Processes, goals: Sequence[str]) -> str:
    """``goals`` as one lifelong group from the mission's start, each reached."""
    client = Goals(mission)
    mission.start_group(WORLD_SEED, 0, 90.0)
    lines = []
    for i, goal in enumerate(goals):
        if i:
            mission.continue_group(60.0)
        lines.append(reach(mission, processes, client, goal))
    return "; ".join(lines)


@pytest.mark.parametrize("mission", ["discrete", "continuous"], indirect=True)
def test_a_goal_then_ctrl_c_on_a_velocity_driven_base(
    mission: MissionClient, processes: Processes, tmp_path: Path
) -> None:
    """The cup through the action on the cmd_vel base, reached; then oval_goal's Ctrl-C
    mid-goal cancels it and leaves the base standing. In both motion modes: the paper's
    discrete actions through base_controller/execute, and the continuous mode's paths
    through base_controller/follow_path."""
    began = time.monotonic()
    base = Base(mission)
    line = reach_all(mission, processes, GOALS[:1])
    assert any(s.linear > 0.3 for s in base.cmd_vel), "the quick profile was in force"
    one_goal = time.monotonic() - began

    # Ctrl-C to oval_goal while the base drives: the goal ends "cancelled", exit 130, and
    # the base is left standing: its last Twist is zero and odometry shows it at rest.
    mission.continue_group(60.0)
    out = tmp_path / "oval_goal.log"
    proc = subprocess.Popen([executable("oval_goal"), "bathtub"], stdout=out.open("wb"),
                            stderr=subprocess.STDOUT, env=os.environ.copy())
    mission.wait(lambda: out.read_text().count(" steps, ") >= 3, 90.0,
                 "oval_goal to report progress")

    def driving() -> bool:  # the newest command is a fresh non-zero one: an action runs
        s = base.cmd_vel[-1] if base.cmd_vel else None
        return bool(s and (s.linear or s.angular) and time.monotonic() - s.received < 0.05)
    mission.wait(driving, 60.0, "the base to drive")
    interrupted = time.monotonic()
    proc.send_signal(signal.SIGINT)
    mission.wait(lambda: proc.poll() is not None, 90.0, "oval_goal to exit")
    text = out.read_text()
    assert proc.returncode == 130, text
    assert "result: cancelled" in text, text
    assert last_status(mission, "bathtub").outcome == "cancelled"
    mission.wait(base.at_rest, 30.0, "odometry at rest after the cancel")
    rest_seen = time.monotonic()
    mission.wait(lambda: time.monotonic() > rest_seen + 1.0, 5.0, "a second of quiet")
    last = base.cmd_vel[-1]
    assert (last.linear, last.angular) == (0.0, 0.0), last
    assert any(s.received > interrupted for s in base.cmd_vel), "a Twist after the Ctrl-C"
    late = [s for s in base.cmd_vel if s.received > rest_seen and (s.linear or s.angular)]
    assert not late, late
    assert base.at_rest(), "nothing moved the base after the cancel"
    assert all(p.poll() is None for p, _ in processes.procs), "every node still runs"
    stop_base_controller(processes)
    print(f"\n{line}; goal {one_goal:.0f} s, whole test {time.monotonic() - began:.0f} s "
          "(graph start-up excluded)")


def test_real_robot_config_sets_only_declared_parameters(
    processes: Processes, probe: Probe, tmp_path: Path
) -> None:
    """config/real_robot.yaml: each node's section holds parameters that node declares, and
    the node takes their values (a misspelt key would be ignored silently); the ``/**:``
    section (the robot) holds parameters every node that describes the robot declares."""
    check_profile("real_robot.yaml", real_robot_graph(), processes, probe, tmp_path)


def check_profile(file: str, graph: list[NodeSpec], processes: Processes, probe: Probe,
                  tmp_path: Path) -> None:
    """Start ``graph`` (each node with its own file, then ``file``) and check that every
    key of ``file`` is a parameter its node declares and holds the file's value."""
    sections = yaml.safe_load((ROOT / "config" / file).read_text())
    names = [spec.name for spec in graph]
    assert set(sections) <= {"/**", *(f"/**/{n}" for n in names)}, sorted(sections)
    common = flatten(sections.pop("/**", {}).get("ros__parameters", {}))
    assert all(k.startswith("robot.") for k in common), sorted(common)
    for spec in graph:
        extra = {"db_path": str(tmp_path / "memory.sqlite")} if spec.name == "memory" else {}
        spec = with_parameters(spec, **extra)
        processes.start([executable(spec.executable), *spec.ros_args(ROOT / "config")],
                        spec.name)
    for name in names:
        section = sections.get(f"/**/{name}", {}).get("ros__parameters", {})
        lister = probe.node.create_client(ListParameters, f"/{name}/list_parameters")
        declared = set(probe.call(lister, ListParameters.Request(), 90.0).result.names)
        robot = common if "robot.radius" in declared else {}
        shipped = {**robot, **flatten(section)}
        assert set(shipped) <= declared, (name, set(shipped) - declared)
        getter = probe.node.create_client(GetParameters, f"/{name}/get_parameters")
        values = probe.call(getter, GetParameters.Request(names=list(shipped))).values
        for param, value in zip(shipped, values, strict=True):
            assert parameter_value_to_python(value) == pytest.approx(shipped[param]), (
                name, param)


@pytest.mark.skipif(not os.environ.get("OVAL_SLOW_TESTS"), reason="two goals on the cmd_vel "
                    "base: 2.5-6 min on a loaded 2-core machine; set OVAL_SLOW_TESTS=1")
def test_lifelong_pair_of_goals_on_a_velocity_driven_base(
    mission: MissionClient, processes: Processes
) -> None:
    """Cup then sofa of the default mission as one lifelong group, both reached."""
    began = time.monotonic()
    lines = reach_all(mission, processes, GOALS)
    assert all(p.poll() is None for p, _ in processes.procs), "every node still runs"
    stop_base_controller(processes)
    print(f"\n{lines}; both goals {time.monotonic() - began:.0f} s (graph start-up "
          "excluded)")
