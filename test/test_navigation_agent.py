"""Algorithm 1's control flow on a scripted world view (no simulator)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pytest

from oval_ros.actions import Action
from oval_ros.detections import Detection
from oval_ros.mapping.frontiers import Frontier
from oval_ros.mapping.obstacle_map import ObstacleMap, ObstacleMapConfig, OccupancyExport
from oval_ros.navigation.agent import (
    AgentConfig,
    AgentRun,
    FrontierPolicy,
    OvalAgent,
    unsure_goal,
)
from oval_ros.navigation.lifelong import LifelongState
from oval_ros.navigation.percept import Candidate, EndReason, Percept, TargetKind
from oval_ros.navigation.verification import VerificationConfig, describe
from oval_ros.navigation.world_view import RememberedObject

# Verification with its sighting gate, and the frontier score: the benchmark's base (every
# component on). The defaults leave them off (they did not pay, docs/method.md).
GATED = VerificationConfig(min_phi=0.2)


def verifying(**changes: Any) -> AgentConfig:
    """Every component on, with ``changes``."""
    full = AgentConfig(use_verification=True, frontier_policy=FrontierPolicy.SCORE,
                       verification=GATED)
    return dataclasses.replace(full, **changes)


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


def drive(run: AgentRun, start: Percept, world: dict[str, Any],
          view: ScriptedView | None = None) -> list[Action]:
    """A toy kinematic robot: applies actions to a pose (LOOK_DOWN / LOOK_UP tilt its camera
    by 30° in [-60°, 30°] unless world['tilts'] is False). Each frame holds world['see'],
    plus world['see_tilted'] while the camera is tilted down; the entries of ``view`` named
    in world['observed'] (and world['observed_tilted'] while tilted down) gain an
    observation per frame. With world['see_beyond'] = (x, y, r), world['see'] holds only in
    frames taken farther than r from (x, y) (an object the camera loses up close)."""
    x, y, yaw, tilt = start.x, start.y, start.yaw, start.tilt
    step = math.radians(30)
    actions = []
    action = run.start(start)
    while action is not None:
        assert isinstance(action, Action), "the discrete mode yields actions only"
        actions.append(action)
        if action is Action.STOP:
            break
        if action is Action.MOVE_FORWARD:
            x, y = x + 0.25 * math.cos(yaw), y + 0.25 * math.sin(yaw)
        elif action is Action.TURN_LEFT:
            yaw += step
        elif action is Action.TURN_RIGHT:
            yaw -= step
        elif action in (Action.LOOK_UP, Action.LOOK_DOWN) and world.get("tilts", True):
            sign = 1.0 if action is Action.LOOK_UP else -1.0
            tilt = min(max(tilt + sign * step, -2 * step), step)
        down = tilt < -1e-6
        bx, by, br = world.get("see_beyond", (x, y, -1.0))
        see = world.get("see", []) if math.hypot(x - bx, y - by) > br else []
        dets = tuple(see) + tuple(world.get("see_tilted", []) if down else [])
        if view is not None:
            for i in [*world.get("observed", []), *(world.get("observed_tilted", [])
                                                    if down else [])]:
                if i in view.entries:  # not yet rejected
                    c = view.entries[i]
                    view.entries[i] = dataclasses.replace(c, observations=c.observations + 1)
        action = run.step(Percept(x, y, yaw, tilt, False, dets, 100, 100))
    return actions


def test_nothing_known_looks_around_then_walks_until_the_budget() -> None:
    view = ScriptedView(free_room())
    agent = OvalAgent(verifying(max_steps=40), view, LifelongState(), seed=0)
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
    agent = OvalAgent(verifying(), view, LifelongState(), seed=0)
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


@pytest.mark.parametrize("approach_frames", [30, 0])
def test_goal_boxes_over_the_candidate_on_the_way_in_count_as_evidence(
        approach_frames: int) -> None:
    # A table the camera loses within 0.6 m: the 12 views at the stand-off (0.5 m) hold no
    # box of it, the frames of the approach do.
    table = Candidate(7, "coffee table", (2.0, 0.0, 0.4), 0.9)
    view = ScriptedView(free_room(), [table])
    verification = dataclasses.replace(GATED, approach_frames=approach_frames)
    agent = OvalAgent(verifying(max_steps=60, verification=verification), view,
                      LifelongState(), seed=0)
    run = AgentRun(agent, "coffee table", [])
    seen = [Detection("coffee table", 0.8, (40, 60, 60, 80))]
    drive(run, Percept(0.0, 0.0, 0.0, 0.0, False, (), 100, 100),
          {"see": seen, "see_beyond": (2.0, 0.0, 0.6), "observed": [7]}, view)
    check = agent.verifications[0]
    assert run.outcome is not None
    if approach_frames:
        assert check.phi > 0.9 and check.passed and run.outcome.reason is EndReason.VERIFIED
    else:  # the turn's views alone: no sighting, the gate refuses it
        assert check.phi == 0.0 and not check.passed and not run.outcome.stopped


def test_failed_verification_rejects_the_entry_for_the_goal_and_marks_it_tried() -> None:
    fake = Candidate(3, "cup", (-2.0, 0.0, 0.8), 0.5)
    view = ScriptedView(free_room(), [fake])
    lifelong = LifelongState()
    agent = OvalAgent(verifying(max_steps=80), view, lifelong, seed=0)
    run = AgentRun(agent, "cup", [])
    actions = drive(run, Percept(0.0, 0.0, 0.0, 0.0, False, (), 100, 100),
                    {"see": [], "observed": [3]}, view)  # seen in the views, not as a cup
    assert view.rejected == [(3, ["cup"])] and (3, "cup") in lifelong.tried_candidates
    assert len(agent.verifications) == 1
    check = agent.verifications[0]
    assert check.phi == 0.0 and check.score == pytest.approx(0.25) and not check.passed
    assert check.seen and Action.LOOK_DOWN not in actions
    assert run.outcome is not None and run.outcome.candidates_tried == 1
    assert not run.outcome.stopped


LOW_CUP = Candidate(3, "cup", (-2.0, 0.0, 0.1), 0.5)
TILTED_LOOK = [Action.LOOK_DOWN, Action.TURN_LEFT, Action.TURN_RIGHT, Action.TURN_RIGHT,
               Action.TURN_LEFT, Action.LOOK_UP]


def _verification_steps(actions: list[Action]) -> list[Action]:
    """The actions from the first verification turn on (the first 12 turns after a move)."""
    rest = actions[actions.index(Action.MOVE_FORWARD):]
    first_turns = next(i for i in range(len(rest)) if rest[i:i + 12] == [Action.TURN_LEFT] * 12)
    return rest[first_turns:]


def test_an_entry_in_none_of_the_views_is_looked_at_tilted_down_before_rejection() -> None:
    view = ScriptedView(free_room(), [LOW_CUP])
    lifelong = LifelongState()
    agent = OvalAgent(verifying(max_steps=120), view, lifelong, seed=0)
    run = AgentRun(agent, "cup", [])
    actions = drive(run, Percept(0.0, 0.0, 0.0, 0.0, False, (), 100, 100), {}, view)
    assert _verification_steps(actions)[:18] == [Action.TURN_LEFT] * 12 + TILTED_LOOK
    assert len(agent.verifications) == 1
    check = agent.verifications[0]
    assert not check.passed and not check.seen and "none of the views" in describe(check)
    # Unseen level and tilted down (a phantom): rejected as any failed entry.
    assert view.rejected == [(3, ["cup"])] and (3, "cup") in lifelong.tried_candidates
    assert run.outcome is not None and run.outcome.candidates_tried == 1


def test_the_tilted_look_sees_a_low_object_and_stops() -> None:
    view = ScriptedView(free_room(), [LOW_CUP])
    agent = OvalAgent(verifying(max_steps=120), view, LifelongState(), seed=0)
    run = AgentRun(agent, "cup", [])
    seen = [Detection("cup", 0.9, (40, 40, 60, 60))]
    actions = drive(run, Percept(0.0, 0.0, 0.0, 0.0, False, (), 100, 100),
                    {"see_tilted": seen, "observed_tilted": [3]}, view)
    assert _verification_steps(actions) == [Action.TURN_LEFT] * 12 + TILTED_LOOK + [Action.STOP]
    check = agent.verifications[0]
    assert check.passed and check.phi > 0.9  # the three tilted views
    # Counting only boxes over the candidate, the scripted box (at the image centre in all
    # three tilted views) counts in the view facing the cup alone.
    view = ScriptedView(free_room(), [LOW_CUP])
    config = verifying(max_steps=120,
                       verification=dataclasses.replace(GATED, phi_at_candidate=True))
    agent = OvalAgent(config, view, LifelongState(), seed=0)
    drive(AgentRun(agent, "cup", []), Percept(0.0, 0.0, 0.0, 0.0, False, (), 100, 100),
          {"see_tilted": seen, "observed_tilted": [3]}, view)
    assert agent.verifications[0].passed
    assert agent.verifications[0].phi == pytest.approx(0.9)


@pytest.mark.parametrize("how", ["camera cannot tilt", "look_down off"])
def test_without_a_tilting_camera_the_unseen_entry_is_rejected_level(how: str) -> None:
    view = ScriptedView(free_room(), [LOW_CUP])
    look_down = how != "look_down off"
    config = verifying(max_steps=120, verification=dataclasses.replace(GATED, look_down=look_down))
    agent = OvalAgent(config, view, LifelongState(), seed=0)
    run = AgentRun(agent, "cup", [])
    actions = drive(run, Percept(0.0, 0.0, 0.0, 0.0, False, (), 100, 100),
                    {"tilts": False}, view)
    assert Action.LOOK_UP not in actions
    assert actions.count(Action.LOOK_DOWN) == (1 if look_down else 0)  # tried once, no tilt
    assert not agent.verifications[0].seen and view.rejected == [(3, ["cup"])]


def test_a_camera_left_tilted_by_the_last_goal_is_levelled_first() -> None:
    agent = OvalAgent(verifying(max_steps=20), ScriptedView(free_room()), LifelongState(), 0)
    run = AgentRun(agent, "cup", [])
    actions = drive(run, Percept(0.0, 0.0, 0.0, -math.radians(60), False, (), 100, 100), {})
    assert actions[:3] == [Action.LOOK_UP, Action.LOOK_UP, Action.TURN_LEFT]


def test_without_verification_the_agent_stops_on_arrival() -> None:
    view = ScriptedView(free_room(), [Candidate(1, "cup", (0.0, 2.0, 0.8), 0.1)])
    agent = OvalAgent(AgentConfig(use_verification=False), view, LifelongState(), seed=0)
    run = AgentRun(agent, "cup", [])
    actions = drive(run, Percept(0.0, 0.0, 0.0, 0.0, False, (), 100, 100), {})
    assert run.outcome is not None and run.outcome.reason is EndReason.ARRIVED
    assert actions[-1] is Action.STOP and not agent.verifications


def sofa_behind_a_table() -> ObstacleMap:
    """A 2 x 0.9 m sofa against the top wall (x -1..1, y 2.0..2.9) with a coffee table
    0.2 m in front of it: no free cell within 0.7 m of the sofa's middle."""
    omap = free_room()
    data = omap.to_occupancy().data.copy()
    res, (ox, oy) = omap.resolution, omap.grid.origin

    def block(x0: float, x1: float, y0: float, y1: float) -> None:
        data[round((y0 - oy) / res):round((y1 - oy) / res),
             round((x0 - ox) / res):round((x1 - ox) / res)] = 100
    block(-1.0, 1.0, 2.0, 2.9)
    block(-1.0, 1.0, 1.3, 1.8)
    return ObstacleMap.from_occupancy(OccupancyExport(data, (ox, oy), res), ObstacleMapConfig())


@pytest.mark.parametrize("extent", [math.hypot(2.0, 0.9), 0.0])
def test_a_large_object_is_approached_at_its_side_when_its_middle_is_out_of_reach(
        extent: float) -> None:
    sofa = Candidate(1, "sofa", (0.0, 2.45, 0.4), 0.9, extent=extent)
    view = ScriptedView(sofa_behind_a_table(), [sofa])
    agent = OvalAgent(AgentConfig(use_verification=False, max_steps=120), view,
                      LifelongState(), seed=0)
    run = AgentRun(agent, "sofa", [])
    actions = drive(run, Percept(0.0, -1.0, math.pi / 2, 0.0, False, (), 100, 100), {})
    assert run.outcome is not None
    if extent == 0.0:  # size unknown: only X's own 0.7 m count, and nothing there is free
        assert not run.outcome.stopped
        return
    assert run.outcome.reason is EndReason.ARRIVED
    x, y, yaw = 0.0, -1.0, math.pi / 2  # the toy robot's moves again
    for action in actions:
        yaw += {Action.TURN_LEFT: 1, Action.TURN_RIGHT: -1}.get(action, 0) * math.radians(30)
        if action is Action.MOVE_FORWARD:
            x, y = x + 0.25 * math.cos(yaw), y + 0.25 * math.sin(yaw)
    # Beside the sofa: well inside the 1.0 m success radius of its footprint.
    gap = math.hypot(max(abs(x) - 1.0, 0.0), max(2.0 - y, y - 2.9, 0.0))
    assert gap < 0.6, (x, y)


def test_higher_confidence_wins_then_the_shorter_path() -> None:
    near = Candidate(1, "cup", (1.5, 0.0, 0.8), 0.4)
    far = Candidate(2, "cup", (-2.5, 0.0, 0.8), 0.9)
    twin = Candidate(3, "cup", (-1.5, 1.0, 0.8), 0.9)
    view = ScriptedView(free_room(), [near, far, twin])
    agent = OvalAgent(verifying(), view, LifelongState(), seed=0)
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
        agent = OvalAgent(verifying(max_steps=20), view, LifelongState(), seed=0)
        run = AgentRun(agent, "kettle", [], preferences)
        drive(run, Percept(0.0, 0.0, 0.0, 0.0, False, (), 100, 100), {"see": []})
        target = agent.progress()[1]
        assert target is not None and target.entry_id == first, preferences


class RecordingAgent(OvalAgent):
    """An agent that notes where it stood at each verification."""

    spots: list[tuple[float, float]]

    def _verify(self, candidate: Candidate) -> Any:
        self.spots = [*getattr(self, "spots", []), self._now.xy]
        return (yield from super()._verify(candidate))


@pytest.mark.parametrize("attempts", [1, 0])
def test_an_inconclusive_check_is_repeated_from_another_side_a_clear_one_is_final(
        attempts: int) -> None:
    view = ScriptedView(free_room(), [LOW_CUP])
    config = verifying(max_steps=200, reapproach_attempts=attempts)
    agent = RecordingAgent(config, view, LifelongState(), seed=0)
    drive(AgentRun(agent, "cup", []), Percept(0.0, 0.0, 0.0, 0.0, False, (), 100, 100),
          {"tilts": False}, view)
    assert len(agent.verifications) == 1 + attempts and view.rejected == [(3, ["cup"])]
    if attempts:  # the second stand-off is round the cup from the first (the follower
        # arrives within its tolerance of the chosen point, 135° round), not beside it
        a, b = (math.atan2(p[1] - LOW_CUP.xy[1], p[0] - LOW_CUP.xy[0]) for p in agent.spots)
        assert abs(math.remainder(a - b, 2 * math.pi)) >= math.radians(90)


def test_a_seen_entry_with_no_goal_box_over_it_is_rejected_at_once() -> None:
    view = ScriptedView(free_room(), [LOW_CUP])
    agent = OvalAgent(verifying(max_steps=200, reapproach_attempts=1), view, LifelongState(),
                      seed=0)
    drive(AgentRun(agent, "cup", []), Percept(0.0, 0.0, 0.0, 0.0, False, (), 100, 100),
          {"observed": [3]}, view)
    assert len(agent.verifications) == 1 and agent.verifications[0].seen


def test_with_nothing_left_the_agent_searches_unsearched_space_before_walking() -> None:
    outcomes = {}
    for search in (True, False):
        agent = OvalAgent(verifying(max_steps=80, search_unsearched=search),
                          ScriptedView(free_room(8.0)), LifelongState(), seed=0)
        run = AgentRun(agent, "cup", [])
        drive(run, Percept(0.0, 0.0, 0.0, 0.0, False, (), 100, 100), {})
        assert run.outcome is not None
        outcomes[search] = run.outcome.final_target
    assert outcomes[True] is not None and outcomes[True].kind is TargetKind.VIEWPOINT
    assert outcomes[False] is None  # the random walk has no target


@pytest.mark.parametrize(("known", "competing", "verified"), [
    (True, (), False), (True, ("cup",), False),  # resolved: STOP on arrival (the default)
    (True, ("cup", "vase"), True), (False, (), True),  # ambiguous or unknown: verified
])
def test_a_goal_the_resolver_is_unsure_of_is_verified_with_verification_off(
        known: bool, competing: tuple[str, ...], verified: bool) -> None:
    assert unsure_goal(known, competing) is verified
    fake = Candidate(3, "cup", (-2.0, 0.0, 0.8), 0.5)
    view = ScriptedView(free_room(), [fake])
    agent = OvalAgent(AgentConfig(max_steps=80), view, LifelongState(), seed=0)
    run = AgentRun(agent, "cup", [], verify=unsure_goal(known, competing))
    drive(run, Percept(0.0, 0.0, 0.0, 0.0, False, (), 100, 100), {"observed": [3]}, view)
    assert run.outcome is not None
    if verified:  # no cup in any view: rejected, never a STOP
        assert len(agent.verifications) == 1 and not run.outcome.stopped
    else:
        assert agent.verifications == [] and run.outcome.reason is EndReason.ARRIVED
