"""Algorithm 1's control flow on a scripted world view (no simulator)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
import pytest

from oval_ros.actions import Action
from oval_ros.detections import Detection
from oval_ros.mapping.frontiers import Frontier
from oval_ros.mapping.obstacle_map import ObstacleMap, ObstacleMapConfig, OccupancyExport
from oval_ros.navigation.agent import AgentConfig, AgentRun, OvalAgent
from oval_ros.navigation.lifelong import LifelongState
from oval_ros.navigation.percept import Candidate, EndReason, Percept, TargetKind
from oval_ros.navigation.world_view import RememberedObject


def free_room(size_m: float = 6.0) -> ObstacleMap:
    """A fully explored square room with a wall border, centred on the origin."""
    res = 0.05
    n = int(size_m / res)
    data = np.zeros((n, n), np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    return ObstacleMap.from_occupancy(OccupancyExport(data, (-size_m / 2, -size_m / 2), res),
                                      ObstacleMapConfig())


class ScriptedView:
    """A world view with a fixed map and a dict of memory candidates."""

    def __init__(self, omap: ObstacleMap, candidates: Sequence[Candidate] = ()) -> None:
        self.omap = omap
        self.entries = {c.id: c for c in candidates}
        self.rejected: list[tuple[int, list[str]]] = []

    def obstacle_map(self) -> ObstacleMap:
        return self.omap

    def frontiers(self, robot_xy: tuple[float, float]) -> list[Frontier]:
        return []

    def candidates(self, terms: Sequence[str], preferences: Sequence[str] = ()
                   ) -> list[Candidate]:
        return [dataclasses.replace(c, preferred=any(p in c.label.split() for p in preferences))
                for c in self.entries.values() if any(t in c.label for t in terms)]

    def remembered_objects(self) -> list[RememberedObject]:
        return [(c.xy, c.label) for c in self.entries.values()]

    def reject_entry(self, entry_id: int, terms: Sequence[str]) -> bool:
        self.rejected.append((entry_id, list(terms)))
        return self.entries.pop(entry_id, None) is not None


def drive(run: AgentRun, start: Percept, world: dict[str, object]) -> list[Action]:
    """A toy kinematic robot: applies actions to a pose; detections from world['see']."""
    import math

    x, y, yaw = start.x, start.y, start.yaw
    actions = []
    action = run.start(start)
    while action is not None:
        actions.append(action)
        if action is Action.STOP:
            break
        if action is Action.MOVE_FORWARD:
            x, y = x + 0.25 * math.cos(yaw), y + 0.25 * math.sin(yaw)
        elif action is Action.TURN_LEFT:
            yaw += math.radians(30)
        elif action is Action.TURN_RIGHT:
            yaw -= math.radians(30)
        see = world.get("see")
        dets = tuple(see) if isinstance(see, list) else ()
        action = run.step(Percept(x, y, yaw, 0.0, False, dets, 100, 100))
    return actions


def test_nothing_known_looks_around_then_walks_until_the_budget() -> None:
    view = ScriptedView(free_room())
    agent = OvalAgent(AgentConfig(max_steps=40), view, LifelongState(), seed=0)
    run = AgentRun(agent, "cup", [])
    actions = drive(run, Percept(0.0, 0.0, 0.0, 0.0, False, (), 100, 100), {})
    assert actions[:12] == [Action.TURN_LEFT] * 12
    assert len(actions) == 40 and Action.STOP not in actions
    assert Action.MOVE_FORWARD in actions[12:]  # the random walk
    assert run.outcome is not None and not run.outcome.stopped
    assert run.outcome.reason is EndReason.STEP_BUDGET and run.outcome.steps == 40
    with pytest.raises(RuntimeError):
        run.step(Percept(0.0, 0.0, 0.0, 0.0, False, (), 100, 100))


def test_candidate_is_reached_verified_and_stopped_at() -> None:
    cup = Candidate(7, "red cup", (2.0, 0.0, 0.8), 0.9)
    view = ScriptedView(free_room(), [cup])
    agent = OvalAgent(AgentConfig(), view, LifelongState(), seed=0)
    run = AgentRun(agent, "cup", [])
    seen = [Detection("red cup", 0.9, (40, 40, 60, 60))]
    actions = drive(run, Percept(0.0, 0.0, 0.0, 0.0, False, (), 100, 100), {"see": seen})
    out = run.outcome
    assert out is not None and out.stopped and out.reason is EndReason.VERIFIED
    assert out.memory_used and out.final_target is not None
    assert out.final_target.kind is TargetKind.CANDIDATE and out.final_target.entry_id == 7
    # look around, 6 forward moves (to within 0.7 - 0.25 m of the cup), 12 views, STOP
    assert actions.count(Action.MOVE_FORWARD) == 6 and actions[-1] is Action.STOP
    assert actions[-13:-1] == [Action.TURN_LEFT] * 12
    assert out.steps == len(actions) == 12 + 6 + 12 + 1


def test_failed_verification_rejects_the_entry_for_the_goal_and_marks_it_tried() -> None:
    fake = Candidate(3, "cup", (-2.0, 0.0, 0.8), 0.5)
    view = ScriptedView(free_room(), [fake])
    lifelong = LifelongState()
    agent = OvalAgent(AgentConfig(max_steps=80), view, lifelong, seed=0)
    run = AgentRun(agent, "cup", [])
    drive(run, Percept(0.0, 0.0, 0.0, 0.0, False, (), 100, 100), {"see": []})
    assert view.rejected == [(3, ["cup"])] and (3, "cup") in lifelong.tried_candidates
    assert len(agent.verifications) == 1
    check = agent.verifications[0]
    assert check.phi == 0.0 and check.score == pytest.approx(0.25) and not check.passed
    assert run.outcome is not None and run.outcome.candidates_tried == 1
    assert not run.outcome.stopped


def test_without_verification_the_agent_stops_on_arrival() -> None:
    view = ScriptedView(free_room(), [Candidate(1, "cup", (0.0, 2.0, 0.8), 0.1)])
    agent = OvalAgent(AgentConfig(use_verification=False), view, LifelongState(), seed=0)
    run = AgentRun(agent, "cup", [])
    actions = drive(run, Percept(0.0, 0.0, 0.0, 0.0, False, (), 100, 100), {})
    assert run.outcome is not None and run.outcome.reason is EndReason.ARRIVED
    assert actions[-1] is Action.STOP and not agent.verifications


def test_higher_confidence_wins_then_the_shorter_path() -> None:
    near = Candidate(1, "cup", (1.5, 0.0, 0.8), 0.4)
    far = Candidate(2, "cup", (-2.5, 0.0, 0.8), 0.9)
    twin = Candidate(3, "cup", (-1.5, 1.0, 0.8), 0.9)
    view = ScriptedView(free_room(), [near, far, twin])
    agent = OvalAgent(AgentConfig(), view, LifelongState(), seed=0)
    run = AgentRun(agent, "cup", [])
    drive(run, Percept(0.0, 0.0, 0.0, 0.0, False, (), 100, 100),
          {"see": [Detection("cup", 0.9, (40, 40, 60, 60))]})
    assert run.outcome is not None and run.outcome.final_target is not None
    assert run.outcome.final_target.entry_id == 3


def test_a_goal_modifier_picks_the_candidate_that_holds_it_before_confidence() -> None:
    plain = Candidate(1, "kettle", (2.0, 0.0, 0.8), 0.9)
    kitchen = Candidate(2, "kitchen kettle", (-2.0, 0.0, 0.8), 0.3)
    for preferences, first in (((), 1), (("kitchen",), 2)):
        view = ScriptedView(free_room(), [plain, kitchen])
        agent = OvalAgent(AgentConfig(max_steps=20), view, LifelongState(), seed=0)
        run = AgentRun(agent, "kettle", [], preferences)
        drive(run, Percept(0.0, 0.0, 0.0, 0.0, False, (), 100, 100), {"see": []})
        target = agent.progress()[1]
        assert target is not None and target.entry_id == first, preferences
