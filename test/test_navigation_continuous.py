"""The continuous mode of the agent and the goal runner (no ROS, no simulator).

A toy base executes :class:`Motion` s a little per percept (a path follower that tracks its
path exactly), so each test checks what the agent decides while the base moves."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Generator, Sequence
from typing import Any

import numpy as np
import pytest
from test_navigation_agent import ScriptedView, drive, free_room, verifying

from oval_ros.actions import Action
from oval_ros.detections import Detection
from oval_ros.mapping.follower import FollowerConfig
from oval_ros.mapping.frontiers import Frontier
from oval_ros.mapping.planner import PlannerConfig
from oval_ros.navigation.agent import AgentRun, OvalAgent
from oval_ros.navigation.goal_runner import (
    PARTS,
    CameraPose,
    Finish,
    FrameSync,
    GoalOutcome,
    GoalRunner,
    MotionAnswer,
    QueryAnswer,
    RunnerConfig,
    SendMotion,
    SendQuery,
)
from oval_ros.navigation.lifelong import LifelongState
from oval_ros.navigation.motion import DECISION_COST, Motion, motion_cost
from oval_ros.navigation.percept import Candidate, EndReason, EpisodeOutcome, Percept, TargetKind

CONTINUOUS = verifying(continuous=True)
START = Percept(0.0, 0.0, 0.0, 0.0, False, (), 100, 100)


class ToyBase:
    """Executes a motion ``speed`` m (then ``turn`` rad) per percept; a new motion replaces
    the one running at once, as the base's follower preempts."""

    def __init__(self, speed: float = 0.1, turn: float = math.radians(20.0)) -> None:
        self.speed, self.turn = speed, turn
        self.motions: list[Motion] = []  # every motion sent (not the repeats)
        self._running: Motion | None = None
        self._waypoint = 0
        self._spun = 0.0

    def advance(self, motion: Motion, pose: list[float]) -> bool:
        """Apply one tick of ``motion`` to ``pose`` (x, y, yaw); True while it runs."""
        if motion != self._running:
            self._running, self._waypoint, self._spun = motion, 0, 0.0
            self.motions.append(motion)
        budget = self.speed
        while self._waypoint < len(motion.path) and budget > 0.0:
            tx, ty = motion.path[self._waypoint]
            d = math.hypot(tx - pose[0], ty - pose[1])
            if d <= budget:
                pose[0], pose[1], budget = tx, ty, budget - d
                self._waypoint += 1
                continue
            pose[2] = math.atan2(ty - pose[1], tx - pose[0])
            pose[0] += budget * math.cos(pose[2])
            pose[1] += budget * math.sin(pose[2])
            return True
        if self._waypoint < len(motion.path):
            return True
        left = motion.spin - self._spun
        if abs(left) > 1e-9:
            step = math.copysign(min(self.turn, abs(left)), left)
            pose[2] += step
            self._spun += step
            if abs(motion.spin - self._spun) > 1e-9:
                return True
        self._running = None
        return False


def drive_continuously(run: AgentRun, base: ToyBase, see: Sequence[Detection] = (),
                       view: ScriptedView | None = None, observed: Sequence[int] = (),
                       limit: int = 5000) -> list[Action | Motion]:
    """Run an episode on the toy base; every frame shows ``see``, and the entries of ``view``
    named in ``observed`` gain an observation per frame."""
    pose = [START.x, START.y, START.yaw]
    out: list[Action | Motion] = []
    command = run.start(START)
    for _ in range(limit):
        if command is None:
            return out
        out.append(command)
        if command is Action.STOP:
            return out
        assert isinstance(command, Motion), f"a discrete {command!r} in continuous mode"
        moving = base.advance(command, pose)
        if view is not None:
            for i in observed:
                if i in view.entries:
                    c = view.entries[i]
                    view.entries[i] = type(c)(**{**c.__dict__,
                                                 "observations": c.observations + 1})
        command = run.step(Percept(pose[0], pose[1], pose[2], 0.0, False, tuple(see), 100,
                                   100, moving=moving))
    raise AssertionError("the episode did not end")


class ViewCounting(OvalAgent):
    """Notes how many views each verification judged."""

    counts: list[int]

    def _judge(self, candidate: Candidate, before: Any, views: Any, images: Any,
               approach: Any) -> Any:
        self.counts = [*getattr(self, "counts", []), len(views)]
        return super()._judge(candidate, before, views, images, approach)


def test_a_candidate_is_reached_verified_in_one_turn_and_stopped_at() -> None:
    cup = Candidate(7, "red cup", (2.0, 0.0, 0.8), 0.9)
    view = ScriptedView(free_room(), [cup])
    agent = ViewCounting(CONTINUOUS, view, LifelongState(), seed=0)
    run = AgentRun(agent, "cup", [])
    base = ToyBase()
    out = drive_continuously(run, base, [Detection("red cup", 0.9, (40, 40, 60, 60))])
    outcome = run.outcome
    assert outcome is not None and outcome.stopped and outcome.reason is EndReason.VERIFIED
    assert outcome.final_target is not None and outcome.final_target.entry_id == 7
    assert out[-1] is Action.STOP and Action.STOP not in out[:-1]
    # a look-around, the trip (one path), facing the cup needs nothing, one verifying turn
    spins = [m.spin for m in base.motions if not m.path]
    assert spins == [pytest.approx(2 * math.pi)] * 2 and base.motions[-1].every_frame
    assert {m.spin_speed for m in base.motions if not m.path} == {CONTINUOUS.turn_speed}
    assert len([m for m in base.motions if m.path]) == 1
    assert agent.verifications[0].passed
    assert agent.counts == [12]  # a frame near each 30° mark of the turn
    # the budget in steps of the discrete mode: ~24 turns, ~6 forward moves, decisions
    assert 12 + 12 + 5 < outcome.steps < 12 + 12 + 6 + 1 + 0.1 * len(out) + 2


def _frontier(i: int, xy: tuple[float, float]) -> Frontier:
    return Frontier(i, xy, 20, np.zeros((20, 2), dtype=np.int64))


def test_the_continuous_agent_chooses_the_targets_the_discrete_agent_chooses() -> None:
    class FrontierView(ScriptedView):
        def frontiers(self, robot_xy: tuple[float, float]) -> list[Frontier]:
            return [_frontier(0, (2.0, 1.5)), _frontier(1, (-2.0, -1.0))]

    chosen: dict[bool, list[Any]] = {}
    for continuous in (False, True):
        mug = Candidate(5, "mug", (-1.5, 2.0, 0.8), 0.6)
        view = FrontierView(free_room(), [mug])
        config = verifying(continuous=continuous, max_steps=120)
        if continuous:  # the node's continuous mode drives paths with a soft clearance
            config = dataclasses.replace(config, follower=FollowerConfig(
                planner=PlannerConfig(clearance=0.1)))

        class Recording(OvalAgent):
            seen: list[Any]

            def _go_to(self, goal_xy: Any, radius: Any, watch: Any) -> Any:
                self.seen.append((self.phase, goal_xy))
                return (yield from super()._go_to(goal_xy, radius, watch))

        agent = Recording(config, view, LifelongState(), seed=3)
        agent.seen = []
        run = AgentRun(agent, "cup", ["mug"])
        if continuous:
            drive_continuously(run, ToyBase(), view=view, observed=[5])
        else:
            drive(run, START, {"observed": [5]}, view)
        chosen[continuous] = [(phase, tuple(round(v, 6) for v in xy))
                              for phase, xy in agent.seen]
    assert chosen[True] == chosen[False]
    # the mug first, both frontiers, then a viewpoint over space not yet searched
    assert [phase for phase, _ in chosen[True]] == ["going_to_candidate", "exploring",
                                                    "exploring", "searching"]


def test_a_new_candidate_interrupts_a_trip_while_the_base_moves() -> None:
    class Appearing(ScriptedView):
        def frontiers(self, robot_xy: tuple[float, float]) -> list[Frontier]:
            return [_frontier(0, (2.5, 0.0))]

    view = Appearing(free_room())
    agent = OvalAgent(verifying(continuous=True, max_steps=200), view, LifelongState(),
                      seed=0)
    run = AgentRun(agent, "cup", [])
    pose = [0.0, 0.0, 0.0]
    base = ToyBase()
    command = run.start(START)
    phases = []
    while command is not None and command is not Action.STOP:
        assert isinstance(command, Motion)
        moving = base.advance(command, pose)
        phases.append(agent.phase)
        if agent.phase == "exploring" and pose[0] > 1.0 and 9 not in view.entries:
            view.entries[9] = Candidate(9, "cup", (0.0, 2.0, 0.8), 0.9)
        command = run.step(Percept(pose[0], pose[1], pose[2], 0.0, False,
                                   (Detection("cup", 0.9, (40, 40, 60, 60)),), 100, 100,
                                   moving=moving))
    assert "exploring" in phases and phases[-1] == "verifying"
    assert pose[0] < 2.0, "the trip to the frontier was left for the cup"
    assert run.outcome is not None and run.outcome.stopped
    assert run.outcome.final_target is not None
    assert run.outcome.final_target.kind is TargetKind.CANDIDATE


def test_a_blocked_base_replans_around_the_bump() -> None:
    view = ScriptedView(free_room(), [Candidate(7, "cup", (2.0, 0.0, 0.8), 0.9)])
    agent = OvalAgent(verifying(continuous=True, max_steps=200), view, LifelongState(),
                      seed=0)
    run = AgentRun(agent, "cup", [])
    command = run.start(START)
    while isinstance(command, Motion) and not command.path:  # the look-around
        command = run.step(Percept(0.0, 0.0, 0.0, 0.0, False, (), 100, 100, moving=False))
    assert isinstance(command, Motion) and command.path
    first = command
    # The base stopped before something on the way: the agent marks it and plans anew.
    command = run.step(Percept(0.3, 0.0, 0.0, 0.0, True, (), 100, 100, moving=False))
    assert isinstance(command, Motion) and command.path and command != first
    # Marks across the front of the base: on an arc what stopped it may be beside it.
    assert len(agent._bumps) == 3
    bearings = sorted(round(math.degrees(math.atan2(by, bx - 0.3))) for bx, by in agent._bumps)
    assert bearings == [-45, 0, 45]


def test_nothing_known_ends_on_the_budget_charged_by_motion() -> None:
    agent = OvalAgent(verifying(continuous=True, max_steps=40), ScriptedView(free_room()),
                      LifelongState(), seed=0)
    run = AgentRun(agent, "cup", [])
    drive_continuously(run, ToyBase())
    assert run.outcome is not None and not run.outcome.stopped
    assert run.outcome.reason is EndReason.STEP_BUDGET and 40 <= run.outcome.steps <= 45


def test_motion_cost_is_in_discrete_steps() -> None:
    assert motion_cost((0, 0, 0), (0.5, 0, 0)) == pytest.approx(2 + DECISION_COST)
    assert motion_cost((0, 0, 3.0), (0, 0, -3.0)) == pytest.approx(
        (2 * math.pi - 6.0) / math.radians(30) + DECISION_COST)
    with pytest.raises(ValueError):
        Motion(((0.0, math.nan),))


# --- the goal runner in continuous mode ---------------------------------------------------
MS = 1_000_000
TERMS = QueryAnswer(True, "cup", ("cup",), ("goal",), (), True)


class MotionScript:
    """Yields ``motions`` (each repeated while the base reports it moving), then STOP."""

    def __init__(self, motions: Sequence[Motion]) -> None:
        self.motions = list(motions)
        self.percepts: list[Percept] = []
        self.verifications: list[Any] = []
        self.phase = "exploring"
        self.steps = 0

    def run(self, goal: str, synonyms: Sequence[str], percept: Percept,
            preferences: Sequence[str] = (), verify: bool = False
            ) -> Generator[Action | Motion, Percept, EpisodeOutcome]:
        self.percepts.append(percept)
        for motion in self.motions:
            while True:
                self.steps += 1
                seen = yield motion
                self.percepts.append(seen)
                if not seen.moving:
                    break
        yield Action.STOP
        return EpisodeOutcome(True, EndReason.VERIFIED, self.steps, 0, 0, False, None)


class Rig:
    def __init__(self, motions: Sequence[Motion]) -> None:
        self.frames = FrameSync(_Quiet())
        self.frames.set_camera(160, 120)
        self.agent = MotionScript(motions)
        self.now = 0.0
        config = RunnerConfig(sync_timeout=1.0, step_timeout=2.0, redecide_period=0.5)
        self.runner = GoalRunner("g1", "cup", [], self.frames, self._make_run, config,
                                 _Quiet(), 0.0, "base_controller/follow_path")

    def _make_run(self, answer: QueryAnswer) -> AgentRun:
        return AgentRun(self.agent, "cup", [])  # type: ignore[arg-type]

    def tick(self, dt: float = 0.0) -> Any:
        self.now += dt
        return self.runner.tick(self.now, True)

    def frame(self, ms: int, x: float) -> None:
        stamp = ms * MS
        self.frames.add_detections(stamp, [])
        self.frames.add_pose(stamp, CameraPose(x, 0.0, 0.0, 0.0))
        for name in PARTS:
            self.frames.add_part(name, stamp)


class _Quiet:
    def info(self, text: str) -> None:
        pass

    def warn(self, text: str) -> None:
        pass

    def drop(self, reason: str, detail: str) -> None:
        pass


def test_the_runner_sends_a_motion_once_and_re_decides_at_its_period() -> None:
    path = Motion(((0.0, 0.0), (2.0, 0.0)))
    spin = Motion(spin=math.pi, every_frame=True)
    rig = Rig([path, spin])
    rig.frame(100, 0.0)
    assert rig.tick() == SendQuery("cup", ())
    rig.runner.on_query_answer(TERMS)
    assert rig.tick() == SendMotion(path)
    rig.frame(200, 0.1)
    assert rig.tick(0.1) is None, "no re-decision before the period"
    rig.frame(300, 0.2)
    assert rig.tick(0.5) is None, "the same motion again: nothing is sent"
    assert [p.x for p in rig.agent.percepts] == [0.0, pytest.approx(0.2)]
    assert rig.agent.percepts[-1].moving
    # The base arrives; the decision waits for the frame after it stopped.
    rig.runner.on_motion_answer(MotionAnswer(True, "arrived", False, 500 * MS))
    assert rig.tick() is None and rig.runner.waiting_for == 500 * MS
    rig.frame(500, 2.0)
    assert rig.tick() == SendMotion(spin)
    assert not rig.agent.percepts[-1].moving
    rig.frame(600, 2.0)
    assert rig.tick(0.01) is None, "every frame for a motion that asks: decided at once"
    assert len(rig.agent.percepts) == 4
    rig.runner.on_motion_answer(MotionAnswer(True, "arrived", False, 700 * MS))
    rig.frame(700, 2.0)
    assert rig.tick() == Finish(GoalOutcome.STOPPED, "STOP (verified)")
    assert rig.runner.steps == 4 and rig.runner.path_length == pytest.approx(2.0)


def test_a_failed_motion_or_no_frame_while_moving_ends_the_goal_in_an_error() -> None:
    for failure in ("answer", "silence"):
        rig = Rig([Motion(((0.0, 0.0), (2.0, 0.0)))])
        rig.frame(100, 0.0)
        rig.tick()
        rig.runner.on_query_answer(TERMS)
        assert isinstance(rig.tick(), SendMotion)
        if failure == "answer":
            rig.runner.on_motion_answer(MotionAnswer(False, "rejected: frame 'map'"))
            end = rig.tick()
            assert isinstance(end, Finish) and "rejected" in end.message
        else:
            assert rig.tick(1.9) is None
            end = rig.tick(0.2)
            assert isinstance(end, Finish) and "while the base moved" in end.message
        assert end.outcome is GoalOutcome.ERROR


def test_redecide_period_must_be_positive() -> None:
    with pytest.raises(ValueError):
        RunnerConfig(redecide_period=0.0)
    assert np.isfinite(RunnerConfig().redecide_period)
