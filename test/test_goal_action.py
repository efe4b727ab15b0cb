"""Goals through the ``navigation/find_object`` action and the ``oval_goal`` command.

All five executables run as processes (as in test_navigation_graph.py); the action shares
the service's acceptance rule, its feedback mirrors navigation/status, and a cancel through
either interface ends the goal "cancelled".
"""

from __future__ import annotations

import os
import signal
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from action_msgs.msg import GoalStatus
from conftest import Probe, Processes, executable
from oval_interfaces.action import FindObject
from oval_interfaces.msg import NavigationStatus
from oval_interfaces.srv import RequestGoal
from rcl_interfaces.srv import GetParameters
from rclpy.action import ActionClient
from rclpy.node import NodeNameNonExistentError
from std_srvs.srv import Trigger

from oval_ros.mission.client import MissionClient

WORLD_SEED = 4
# Small enough for quick goals, large enough that a cancel sent after the first feedback
# lands while the goal still runs (a step takes 0.05-0.5 s here).
MAX_STEPS = 60


def start_graph(processes: Processes, db: Path) -> None:
    reliable = ["-p", "reliable_sensors:=true"]
    params = {
        "sim_bridge": ["-p", f"world_seed:={WORLD_SEED}", "-p", "width:=160",
                       "-p", "height:=120", "-p", "load_on_start:=false"],
        "auto_labeller": reliable,
        "mapping": reliable,
        "memory": [*reliable, "-p", f"db_path:={db}"],
        "navigation": [*reliable, "-p", f"max_steps:={MAX_STEPS}"],
    }
    for name, extra in params.items():
        processes.start([executable(name), "--ros-args", *extra], name)


@pytest.fixture
def mission(processes: Processes, tmp_path: Path) -> Iterator[MissionClient]:
    start_graph(processes, tmp_path / "memory.sqlite")
    client = MissionClient()
    client.wait_ready(60.0)
    client.start_group(WORLD_SEED, 0, 60.0)
    yield client
    client.close()


class Goals:
    """An action client on the mission's node, spun by the mission's executor."""

    def __init__(self, mission: MissionClient) -> None:
        self.mission = mission
        self.client = ActionClient(mission.node, FindObject, "navigation/find_object")
        mission.wait(self.client.server_is_ready, 30.0, "the find_object action server")

    def send(self, goal: str, feedback: list[Any] | None = None) -> Any:
        """Send a goal; its (accepted or rejected) goal handle."""
        future = self.client.send_goal_async(
            FindObject.Goal(goal=goal),
            feedback_callback=None if feedback is None else feedback.append)
        self.mission.wait(future.done, 30.0, f"an answer to goal {goal!r}")
        return future.result()

    def result(self, handle: Any, timeout: float = 120.0) -> Any:
        """The goal's GetResult response (status + FindObject.Result)."""
        future = handle.get_result_async()
        self.mission.wait(future.done, timeout, "the goal's result")
        return future.result()


def last_status(mission: MissionClient, goal: str) -> NavigationStatus:
    """The final navigation/status of the last goal named ``goal`` (waits for it)."""
    def done() -> bool:
        return bool(mission.status) and mission.status[-1].goal == goal and (
            mission.status[-1].state == NavigationStatus.STATE_DONE)
    mission.wait(done, 30.0, f"the final status of {goal!r}")
    return mission.status[-1]


def test_action_result_feedback_refusals_and_cancel(
    mission: MissionClient, processes: Processes
) -> None:
    goals = Goals(mission)
    for bad in ("", "   ", "wall", "x" * 5000, "please find the"):
        assert not goals.send(bad).accepted, bad[:20]
    feedback: list[Any] = []
    first = goals.send("cup", feedback)
    assert first.accepted
    assert not goals.send("toilet").accepted, "one goal at a time"
    busy = mission.call(mission.request, RequestGoal.Request(goal="toilet"))
    assert not busy.accepted and "busy" in busy.reason, "the service shares the rule"

    answer = goals.result(first)
    result = answer.result
    assert result.outcome in ("stopped", "step_budget_exhausted"), result
    assert result.stopped == (result.outcome == "stopped")
    assert answer.status == (GoalStatus.STATUS_SUCCEEDED if result.stopped
                             else GoalStatus.STATUS_ABORTED)
    assert 0 < result.steps <= MAX_STEPS and result.path_length >= 0.0
    assert result.terms[0] == "cup" and result.goal_known and "lexicon" in result.term_sources
    # Feedback is the status stream: every state seen, the last one the goal's end.
    mission.wait(lambda: feedback[-1].feedback.state == NavigationStatus.STATE_DONE, 10.0,
                 "the final feedback")
    states = [f.feedback.state_name for f in feedback]
    assert states[0] == "looking_around" and states[-1] == "done", states
    steps = [f.feedback.steps for f in feedback]
    assert steps == sorted(steps) and steps[-1] == result.steps
    assert feedback[-1].feedback.terms == result.terms
    assert list(result.modifiers) == [] and feedback[-1].feedback.modifiers == result.modifiers
    status = last_status(mission, "cup")
    assert (status.outcome, status.steps) == (result.outcome, result.steps)
    late = first.cancel_goal_async()
    mission.wait(late.done, 30.0, "the answer to a late cancel")
    assert not late.result().goals_canceling, "a finished goal cannot be cancelled"

    # Cancel through the action: the goal ends "cancelled" and the handle is canceled.
    running: list[Any] = []
    second = goals.send("bathtub", running)
    assert second.accepted
    mission.wait(lambda: len(running) >= 2, 60.0, "feedback of the second goal")
    cancel = second.cancel_goal_async()
    mission.wait(cancel.done, 30.0, "the cancel answer")
    assert len(cancel.result().goals_canceling) == 1
    answer = goals.result(second)
    assert answer.status == GoalStatus.STATUS_CANCELED
    assert answer.result.outcome == "cancelled" and not answer.result.stopped
    assert last_status(mission, "bathtub").outcome == "cancelled"

    # navigation/cancel ends an action goal the same way; with no cancel request on the
    # handle, the handle aborts (outcome "cancelled").
    running.clear()
    third = goals.send("toilet", running)
    assert third.accepted, "idle again after the cancel"
    mission.wait(lambda: len(running) >= 1, 60.0, "feedback of the third goal")
    assert mission.call(mission.cancel, Trigger.Request()).success
    answer = goals.result(third)
    assert answer.status == GoalStatus.STATUS_ABORTED
    assert answer.result.outcome == "cancelled"
    assert all(p.poll() is None for p, _ in processes.procs)


def oval_goal(log: Path, *args: str) -> subprocess.Popen[bytes]:
    """``oval_goal`` as a user runs it, output (stdout + stderr) into ``log``."""
    return subprocess.Popen([executable("oval_goal"), *args], stdout=log.open("wb"),
                            stderr=subprocess.STDOUT, env=os.environ.copy())


def test_oval_goal_runs_refuses_and_cancels_on_ctrl_c(
    mission: MissionClient, processes: Processes, tmp_path: Path
) -> None:
    log = tmp_path / "run.log"
    proc = oval_goal(log, "the cup", "--synonym", "mug", "--timeout", "120")
    code = proc.wait(timeout=180)  # a bound on a hang; --timeout bounds the goal
    out = log.read_text()
    results = [line for line in out.splitlines() if line.startswith("result: ")]
    assert code in (0, 1) and len(results) == 1, out
    assert results[0].startswith("result: stopped" if code == 0 else "result: "), out
    assert "understood as: cup" in out and out.count(" steps, ") >= 2, out
    assert last_status(mission, "the cup").outcome == results[0].split()[1].rstrip(";")

    refused = tmp_path / "refused.log"
    assert oval_goal(refused, "wall").wait(timeout=60) == 2
    assert "rejected" in refused.read_text()
    assert oval_goal(refused, "wall", "--via", "service").wait(timeout=60) == 2
    assert "junk" in refused.read_text(), "the service's reason is printed"

    for goal, via in (("bathtub", "action"), ("toilet", "service")):
        log = tmp_path / f"{via}.log"
        proc = oval_goal(log, goal, "--via", via)
        mission.wait(lambda: " steps, " in log.read_text(), 60.0,  # noqa: B023 (now)
                     f"oval_goal --via {via} to report progress")
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=90)
        out = log.read_text()
        assert code == 130, out
        assert "result: cancelled" in out, out
        assert last_status(mission, goal).outcome == "cancelled"


def test_action_service_names_the_client_that_executes_actions(
    processes: Processes, probe: Probe
) -> None:
    processes.start([executable("navigation"), "--ros-args",
                     "-p", "action_service:=base_controller/execute"], "navigation")

    def clients() -> list[str]:
        try:
            found = probe.node.get_client_names_and_types_by_node("navigation", "/")
        except NodeNameNonExistentError:  # not discovered yet
            return []
        return [name for name, _ in found]
    assert probe.wait(lambda: "/memory/query" in clients(), 30.0), processes.log_text(
        "navigation")
    assert "/base_controller/execute" in clients() and "/sim/step" not in clients()
    getter = probe.node.create_client(GetParameters, "/navigation/get_parameters")
    value = probe.call(getter, GetParameters.Request(names=["action_service"])).values[0]
    assert value.string_value == "base_controller/execute"
