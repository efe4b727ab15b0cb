"""Topic level: all five executables as processes, goals through the service.

Also the "one core, two harnesses" promise: the ROS graph takes exactly the steps the
in-process harness takes for the same world, seed and start.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from conftest import Processes, executable
from oval_interfaces.msg import NavigationStatus
from oval_interfaces.srv import RequestGoal

from oval_ros.benchmark.inprocess import InProcessSystem, SystemConfig
from oval_ros.mission.client import GoalRecord, MissionClient
from sim_bridge.session import default_start
from sim_bridge.simulator import SimConfig
from sim_bridge.world_generator import generate_world

WORLD_SEED = 4
GOALS = ["cup", "sofa"]


def start_graph(processes: Processes, db: Path) -> None:
    reliable = ["-p", "reliable_sensors:=true"]
    params = {
        "sim_bridge": ["-p", f"world_seed:={WORLD_SEED}", "-p", "width:=160",
                       "-p", "height:=120", "-p", "load_on_start:=false"],
        "auto_labeller": reliable,
        "mapping": reliable,
        "memory": [*reliable, "-p", f"db_path:={db}"],
        "navigation": [*reliable, "-p", "max_steps:=300"],
    }
    for name, extra in params.items():
        processes.start([executable(name), "--ros-args", *extra], name)


@pytest.fixture
def mission(processes: Processes, tmp_path: Path) -> MissionClient:
    start_graph(processes, tmp_path / "memory.sqlite")
    client = MissionClient()
    client.wait_ready(60.0)
    yield client
    client.close()


def in_process_steps() -> list[tuple[int, bool, bool]]:
    world = generate_world(WORLD_SEED)
    start = default_start(world, 0, WORLD_SEED)
    cfg = SystemConfig(sim=SimConfig(width=160, height=120))
    with InProcessSystem(world, cfg, seed=0) as system:
        results = system.run_group(GOALS, "g", start)
    return [(r.steps, r.success, r.outcome.memory_used) for r in results]


def test_two_goals_memory_refusals_and_identity(
    mission: MissionClient, processes: Processes
) -> None:
    mission.start_group(WORLD_SEED, 0, 60.0)
    records = []
    for i, goal in enumerate(GOALS):
        if i:
            mission.continue_group(60.0)
        records.append(mission.run_goal(GoalRecord(i, goal, goal), "g", 300.0))
    assert all(r.outcome in ("stopped", "step_budget_exhausted") for r in records)
    assert any(r.success for r in records)
    assert records[1].memory_used, "the sofa was seen while searching the cup"
    assert all(math.isfinite(r.shortest) and 0.0 <= r.spl <= 1.0 for r in records)
    ros = [(r.steps, r.success, r.memory_used) for r in records]
    assert ros == in_process_steps(), processes.log_text("navigation")[-2000:]


def test_bad_goals_busy_and_cancel(mission: MissionClient, processes: Processes) -> None:
    mission.start_group(WORLD_SEED, 0, 60.0)
    for bad, reason in (("", "empty"), ("   ", "empty"), ("x" * 5000, "long"),
                        ("bad\x07goal", "printable"), ("wall", "junk"),
                        ("please find the", "nothing to search for"),
                        ("please find the wall", "junk")):
        answer = mission.call(mission.request, RequestGoal.Request(goal=bad))
        assert not answer.accepted and reason in answer.reason, (bad[:20], answer.reason)
    first = mission.call(mission.request, RequestGoal.Request(goal="the white bathtub"))
    assert first.accepted and first.goal_id
    busy = mission.call(mission.request, RequestGoal.Request(goal="toilet"))
    assert not busy.accepted and "busy" in busy.reason
    mission.wait(lambda: bool(mission.status) and mission.status[-1].goal_id == first.goal_id
                 and mission.status[-1].steps > 2, 60.0, "the goal to run")
    understood = mission.status[-1]  # the goal as the memory node resolved it, whole
    assert understood.terms[0] == "bathtub" and "tub" in understood.terms
    assert understood.goal_known and "lexicon" in understood.term_sources
    assert list(understood.modifiers) == ["white"]
    from std_srvs.srv import Trigger

    assert mission.call(mission.cancel, Trigger.Request()).success
    mission.wait(lambda: mission.status[-1].state == NavigationStatus.STATE_DONE, 60.0,
                 "the cancelled goal to end")
    assert mission.status[-1].outcome == "cancelled"
    assert not mission.call(mission.cancel, Trigger.Request()).success
    again = mission.call(mission.request, RequestGoal.Request(goal="toilet"))
    assert again.accepted, "idle again after the cancel"
    assert all(p.poll() is None for p, _ in processes.procs)
