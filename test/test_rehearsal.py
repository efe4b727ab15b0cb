"""The real robot's graph rehearsed in simulation: none of the simulator's privileges.

The processes of :func:`oval_ros.mission.graphs.rehearsal_graph` (what
``oval_mission --rehearsal`` and ``launch/oval_rehearsal.launch.py`` start): sim_bridge as a
velocity-driven base publishing only what drivers publish, detections from the ``detector``
node through HTTP from the stand-in model server, ``camera/pose`` from ``camera_pose`` on
odometry, actions driven by ``base_controller``. The cup is reached through the FindObject
action, and nothing the robot's nodes read comes from ground truth. Also: every key of
``config/rehearsal.yaml`` is a parameter its node declares.
"""

from __future__ import annotations

import socket
from collections.abc import Iterator
from pathlib import Path

import pytest
from conftest import ROOT, Probe, Processes, executable
from test_real_base import GROUP, WORLD_SEED, Goals, check_profile, evaluate, tail

from oval_ros.mission.client import MissionClient
from oval_ros.mission.graphs import rehearsal_graph, with_parameters

CONFIG = ROOT / "config"
MAX_STEPS = 300
GOAL_TIMEOUT = 600.0  # s: a bound on a hang; max_steps bounds the goal
# Topics only the simulator's ground truth could fill; in the rehearsal nobody publishes
# them except the camera-pose node (camera/pose, pose) from odometry.
PRIVILEGED = ("camera/segmentation/image_raw", "sim/segmentation_classes")


def free_port() -> int:
    """A TCP port free on the loopback now (the shipped 8765 may be taken by a user's run)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_rehearsal(processes: Processes, db: Path) -> None:
    port = free_port()
    for spec in rehearsal_graph(max_steps=MAX_STEPS):
        extra = {"sim_bridge": {"world_seed": WORLD_SEED, "width": 160, "height": 120,
                                "load_on_start": False},
                 "sim_detection_server": {"port": port},
                 "detector": {"url": f"http://127.0.0.1:{port}/detect"},
                 "memory": {"db_path": str(db)}}.get(spec.name, {})
        spec = with_parameters(spec, **extra)
        processes.start([executable(spec.executable), *spec.ros_args(CONFIG)], spec.name)


@pytest.fixture
def rehearsal(processes: Processes, tmp_path: Path) -> Iterator[MissionClient]:
    start_rehearsal(processes, tmp_path / "memory.sqlite")
    client = MissionClient(rehearsal=True)
    client.wait_ready(120.0)
    yield client
    client.close()


def publishers(mission: MissionClient, topic: str) -> set[str]:
    return {i.node_name for i in mission.node.get_publishers_info_by_topic(f"/{topic}")}


def test_the_cup_through_the_action_with_no_privileged_input(
    rehearsal: MissionClient, processes: Processes
) -> None:
    for topic, nodes in (("camera/pose", {"camera_pose"}), ("detections", {"detector"})):
        # Node names of endpoints are known a little after the endpoints themselves.
        rehearsal.wait(lambda t=topic, n=nodes: publishers(rehearsal, t) == n, 30.0,
                       f"{topic} published by {nodes} alone")
    for topic in PRIVILEGED:
        assert rehearsal.node.count_publishers(topic) == 0, topic
    rehearsal.start_group(WORLD_SEED, 0, 120.0)
    goals = Goals(rehearsal)
    shortest = evaluate(rehearsal, "cup").geodesic_distance
    _, result, feedback = goals.run("cup", GROUP, GOAL_TIMEOUT)
    after = evaluate(rehearsal, "cup")
    logs = (f"{result.outcome}: {result.message}, {result.steps} steps\n"
            f"{tail(processes, 'navigation')}\n{tail(processes, 'detector')}")
    assert result.outcome == "stopped" and result.stopped, logs
    assert after.within_success_distance, f"the evaluator says: not there. {logs}"
    assert 0 < result.steps <= MAX_STEPS and feedback, logs
    assert after.path_length > 0.2, f"the base drove there. {logs}"
    # The detections the memory integrated came through HTTP from the stand-in model.
    assert "requests served" in processes.log_text("sim_detection_server"), logs
    print(f"\ncup: {result.steps} steps, {after.path_length:.2f} m (shortest {shortest:.2f})")


def test_rehearsal_config_sets_only_declared_parameters(
    processes: Processes, probe: Probe, tmp_path: Path
) -> None:
    """config/rehearsal.yaml: each node section holds parameters its node declares, and
    every node that describes the robot takes the robot section's values."""
    check_profile("rehearsal.yaml", rehearsal_graph(), processes, probe, tmp_path)
