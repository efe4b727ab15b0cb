"""The goal runner and frame synchronisation of the navigation node, without ROS.

A scripted agent stands in for Algorithm 1: it emits a fixed list of actions and records
every percept it is given, so each test checks which frame a decision was made on.
"""

from __future__ import annotations

import math
from collections.abc import Generator, Sequence
from typing import Any

import numpy as np
import pytest

from oval_ros.actions import Action
from oval_ros.detections import Detection
from oval_ros.geometry import camera_pose_matrix
from oval_ros.navigation.agent import AgentRun
from oval_ros.navigation.goal_runner import (
    PARTS,
    CameraPose,
    Finish,
    FrameSync,
    GoalOutcome,
    GoalRunner,
    QueryAnswer,
    RunnerConfig,
    SendAction,
    SendQuery,
    StepAnswer,
)
from oval_ros.navigation.percept import EndReason, EpisodeOutcome, Percept

CONFIG = RunnerConfig(sync_timeout=1.0, step_timeout=2.0, start_timeout=0.5)
MS = 1_000_000  # stamps are integer nanoseconds
NS = 1_000_000_000
TERMS = QueryAnswer(True, "cup: lexicon", ("cup", "mug"), ("goal", "lexicon"), ("red",), True)


class Log:
    """A Reporter that keeps everything."""

    def __init__(self) -> None:
        self.infos: list[str] = []
        self.warnings: list[str] = []
        self.drops: list[tuple[str, str]] = []

    def info(self, text: str) -> None:
        self.infos.append(text)

    def warn(self, text: str) -> None:
        self.warnings.append(text)

    def drop(self, reason: str, detail: str) -> None:
        self.drops.append((reason, detail))

    def reasons(self) -> list[str]:
        return [r for r, _ in self.drops]


class ScriptedAgent:
    """Emits ``actions`` in order; a STOP ends the episode stopped, running out of actions
    ends it on the step budget."""

    def __init__(self, actions: Sequence[Action]) -> None:
        self.actions = list(actions)
        self.percepts: list[Percept] = []
        self.verifications: list[Any] = []
        self.phase = "exploring"
        self.goal = ""
        self.preferences: tuple[str, ...] = ()

    def run(self, goal: str, synonyms: Sequence[str], percept: Percept,
            preferences: Sequence[str] = (), verify: bool = False
            ) -> Generator[Action, Percept, EpisodeOutcome]:
        self.goal, self.preferences, self.verify = goal, tuple(preferences), verify
        self.percepts.append(percept)
        for i, action in enumerate(self.actions):
            seen = yield action
            if action is Action.STOP:
                return self._outcome(True, i + 1)
            self.percepts.append(seen)
        return self._outcome(False, len(self.actions))

    @staticmethod
    def _outcome(stopped: bool, steps: int) -> EpisodeOutcome:
        return EpisodeOutcome(stopped, EndReason.VERIFIED if stopped else EndReason.STEP_BUDGET,
                              steps, 0, 0, False, None)


class Rig:
    """Frames, one runner over a scripted agent, and a clock the test moves."""

    def __init__(self, actions: Sequence[Action], camera: bool = True) -> None:
        self.log = Log()
        self.frames = FrameSync(self.log)
        if camera:
            self.frames.set_camera(160, 120)
        self.agent = ScriptedAgent(actions)
        self.answers: list[QueryAnswer] = []
        self.now = 0.0
        self.runner = GoalRunner("g1", "a cup", [], self.frames, self._make_run, CONFIG,
                                 self.log, self.now, "sim/step")

    def _make_run(self, answer: QueryAnswer) -> AgentRun:
        self.answers.append(answer)
        return AgentRun(self.agent, answer.terms[0], answer.terms[1:],  # type: ignore[arg-type]
                        answer.modifiers)

    def tick(self, dt: float = 0.0, query_ready: bool = True) -> Any:
        self.now += dt
        return self.runner.tick(self.now, query_ready)

    def frame(self, ms: int, x: float = 0.0, parts: Sequence[str] = PARTS) -> None:
        """Detections and pose of frame ``ms``, and those of map/frontiers/memory."""
        stamp = ms * MS
        self.frames.add_detections(stamp, [Detection(f"label{ms}", 0.9, (0, 0, 10, 10))])
        self.frames.add_pose(stamp, CameraPose(x, 0.0, 0.0, 0.0))
        for name in parts:
            self.frames.add_part(name, stamp)

    def start(self) -> Any:
        """Query, answer; the command that follows the goal's terms."""
        assert self.tick() == SendQuery("a cup", ())
        assert self.tick() is None, "waits for the answer"
        self.runner.on_query_answer(TERMS)
        return self.tick()

    def answer(self, ms: int, collided: bool = False) -> Any:
        """The executor answers frame ``ms``; the adapter ticks at once (what it returns)."""
        self.runner.on_step_answer(StepAnswer(True, "ok", collided, ms * MS))
        return self.tick()


def test_normal_cycle_decides_on_each_answered_frame_once_everything_arrived() -> None:
    rig = Rig([Action.MOVE_FORWARD, Action.TURN_LEFT, Action.STOP])
    rig.frame(100, x=0.0)
    assert rig.start() == SendAction(Action.MOVE_FORWARD)
    assert rig.agent.goal == "cup" and rig.runner.terms == ["cup", "mug"] and rig.runner.known
    # The memory's resolution is used whole: the run prefers what it names red (the
    # modifiers the resolver kept after spelling correction, never re-parsed here).
    assert rig.answers == [TERMS] and rig.runner.modifiers == ["red"]
    assert rig.agent.preferences == ("red",)
    rig.answer(200, collided=True)
    assert rig.tick() is None and rig.runner.waiting_for == 200 * MS
    rig.frame(200, x=0.25, parts=("map", "frontiers"))
    assert rig.tick(0.1) is None, "memory of frame 200 is not there yet"
    rig.frames.add_part("memory", 200 * MS)
    assert rig.tick() == SendAction(Action.TURN_LEFT)
    rig.answer(300)
    rig.frame(300, x=0.25)
    finish = rig.tick()
    assert finish == Finish(GoalOutcome.STOPPED, "STOP (verified)") and rig.runner.done
    assert [p.detections[0].label for p in rig.agent.percepts] == ["label100", "label200",
                                                                   "label300"]
    assert [p.collided for p in rig.agent.percepts] == [False, True, False]
    assert rig.agent.percepts[0].image_width == 160
    assert rig.runner.steps == 2 and rig.runner.path_length == pytest.approx(0.25)
    assert rig.log.drops == [] and rig.tick() is None


def test_without_any_frame_a_stop_fetches_one_and_is_not_a_step() -> None:
    rig = Rig([Action.STOP])
    assert rig.start() == SendAction(Action.STOP, counted=False)
    rig.answer(50)
    rig.frame(50)
    assert rig.tick() == Finish(GoalOutcome.STOPPED, "STOP (verified)")
    assert rig.runner.steps == 0 and len(rig.agent.percepts) == 1


def test_a_newer_complete_frame_supersedes_one_the_detector_skipped_at_once() -> None:
    rig = Rig([Action.MOVE_FORWARD, Action.STOP])
    rig.frame(100)
    assert rig.start() == SendAction(Action.MOVE_FORWARD)
    rig.answer(200)
    rig.frames.add_pose(200 * MS, CameraPose(9.0, 0.0, 0.0, 0.0))  # never gets detections
    assert rig.tick(0.5) is None, "waits for frame 200 while nothing newer is complete"
    rig.frames.add_pose(300 * MS, CameraPose(0.5, 0.0, 0.0, 0.0))
    rig.frames.add_detections(300 * MS, [Detection("label300", 0.9, (0, 0, 10, 10))])
    assert rig.tick() is None, "then waits for map, frontiers and memory of frame 300"
    for name in PARTS:
        rig.frames.add_part(name, 300 * MS)
    assert isinstance(rig.tick(), Finish), "well within sync_timeout"
    assert rig.agent.percepts[-1].x == 0.5 and rig.log.reasons() == ["skipped_frame"]


def test_lost_frame_with_nothing_newer_fetches_one_then_ends_the_goal_in_an_error() -> None:
    rig = Rig([Action.MOVE_FORWARD, Action.STOP])
    rig.frame(100)
    rig.start()
    rig.answer(200)
    assert rig.tick(1.1) == SendAction(Action.STOP, counted=False), "a fresh frame, once"
    rig.answer(300)
    finish = rig.tick(1.1)
    assert isinstance(finish, Finish) and finish.outcome is GoalOutcome.ERROR
    assert "never arrived" in finish.message and len(rig.agent.percepts) == 1


@pytest.mark.parametrize("late", PARTS)
def test_late_part_decides_on_what_arrived_after_the_sync_timeout(late: str) -> None:
    rig = Rig([Action.MOVE_FORWARD, Action.STOP])
    rig.frame(100)
    rig.start()
    rig.answer(200)
    rig.frame(200, x=0.25, parts=[p for p in PARTS if p != late])
    assert rig.tick(0.5) is None
    assert rig.tick(0.6) == Finish(GoalOutcome.STOPPED, "STOP (verified)")
    assert rig.agent.percepts[-1].x == 0.25
    assert rig.log.reasons() == ["late_frame"] and late in rig.log.drops[0][1]


def test_stale_frames_and_parts_are_refused_and_never_decided_on() -> None:
    rig = Rig([Action.MOVE_FORWARD, Action.MOVE_FORWARD, Action.STOP])
    rig.frame(100)
    rig.start()
    rig.answer(200)
    rig.frame(200)
    assert rig.tick() == SendAction(Action.MOVE_FORWARD)
    rig.answer(300)  # the floor is now frame 300; the previous answer was frame 200
    # A reordered frame from before the previous answer: refused and counted.
    assert not rig.frames.add_detections(100 * MS, [])
    assert not rig.frames.add_pose(100 * MS, CameraPose(7.0, 0.0, 0.0, 0.0))
    assert rig.log.reasons() == ["stale_frame", "stale_frame"]
    # One taken while the last action ran is not needed: refused without a count.
    assert not rig.frames.add_pose(250 * MS, CameraPose(7.0, 0.0, 0.0, 0.0))
    # A map older than the one applied is a reordering: the adapter must not apply it.
    assert not rig.frames.add_part("map", 150 * MS)
    assert rig.frames.add_part("map", 200 * MS), "the same stamp again is not older"
    assert rig.log.reasons() == ["stale_frame"] * 3
    # Frame 300 never comes: the old ones are not used instead (a STOP asks for a fresh
    # one, which never comes either).
    assert rig.tick(1.1) == SendAction(Action.STOP, counted=False)
    rig.answer(400)
    finish = rig.tick(1.1)
    assert isinstance(finish, Finish) and finish.outcome is GoalOutcome.ERROR
    assert all(p.x != 7.0 for p in rig.agent.percepts)


def test_first_frame_is_never_older_than_the_last_answer_of_an_earlier_goal() -> None:
    rig = Rig([Action.STOP])
    rig.frames.action_answered(500 * MS)  # a previous goal's last action
    assert not rig.frames.add_detections(400 * MS, [])
    assert not rig.frames.add_pose(400 * MS, CameraPose(0.0, 0.0, 0.0, 0.0))
    assert rig.start() == SendAction(Action.STOP, counted=False)


def test_time_going_back_resynchronises_on_a_fresh_frame() -> None:
    rig = Rig([Action.MOVE_FORWARD, Action.MOVE_FORWARD, Action.STOP])
    rig.frame(5000, x=3.0)
    assert rig.start() == SendAction(Action.MOVE_FORWARD)
    rig.answer(6000)
    rig.frame(6000, x=3.25)
    assert rig.tick() == SendAction(Action.MOVE_FORWARD)
    # The simulator restarted: its new frame 250 arrives before the answer, so it is stale
    # by then; the answer reveals that time went back.
    rig.frame(250, x=1.0)
    assert rig.answer(250, collided=True) == SendAction(Action.STOP, counted=False)
    assert any("time went back" in w for w in rig.log.warnings)
    assert rig.runner.steps == 2
    rig.frames.add_part("map", 5000 * MS)  # an old publication still in flight
    rig.answer(500)
    rig.frame(500, x=1.0)
    assert rig.tick() == Finish(GoalOutcome.STOPPED, "STOP (verified)")
    last = rig.agent.percepts[-1]
    assert last.detections[0].label == "label500" and last.collided, "the moving action's"
    assert rig.frames.floor == 500 * MS and rig.frames.time_went_back == 1


def test_time_going_back_while_waiting_does_not_wait_forever() -> None:
    rig = Rig([Action.MOVE_FORWARD, Action.STOP])
    rig.frame(5000)
    rig.start()
    # Frame 100 is older than frame 5000 decided on: time went back; a fresh frame comes.
    assert rig.answer(100) == SendAction(Action.STOP, counted=False)
    rig.answer(350)
    rig.frame(350, x=2.0)
    assert rig.tick() == Finish(GoalOutcome.STOPPED, "STOP (verified)")
    assert rig.agent.percepts[-1].x == 2.0


def test_step_timeout_ends_the_goal_in_an_error() -> None:
    rig = Rig([Action.MOVE_FORWARD, Action.STOP])
    rig.frame(100)
    rig.start()
    assert rig.tick(1.9) is None
    finish = rig.tick(0.2)
    assert finish == Finish(GoalOutcome.ERROR, "no answer from sim/step in time")
    rig.answer(200)  # a late answer still raises the floor
    assert rig.frames.floor == 200 * MS and rig.tick() is None


def test_query_service_and_answer_timeouts() -> None:
    rig = Rig([Action.STOP])
    assert rig.runner.needs_query_service
    assert rig.tick(0.4, query_ready=False) is None
    assert rig.tick(0.2, query_ready=False) == Finish(GoalOutcome.ERROR,
                                                       "memory/query is not available")
    rig = Rig([Action.STOP])
    assert isinstance(rig.tick(), SendQuery) and not rig.runner.needs_query_service
    assert rig.tick(2.1) == Finish(GoalOutcome.ERROR, "no answer from memory/query in time")


def test_an_unanswered_query_is_sent_again_and_a_lost_action_followed_by_a_stop() -> None:
    rig = Rig([Action.MOVE_FORWARD, Action.TURN_LEFT, Action.STOP])
    rig.runner.reconfigure(RunnerConfig(sync_timeout=1.0, step_timeout=2.0, query_retry=0.5,
                                        action_retry=0.8))
    rig.frame(100)
    assert rig.tick() == SendQuery("a cup", ())
    assert rig.tick(0.4) is None
    assert rig.tick(0.2) == SendQuery("a cup", ()), "a lost query is asked again"
    assert rig.tick(0.1) is None and rig.runner.retries == 1
    assert any("asking again [1]" in w for w in rig.log.warnings)
    rig.runner.on_query_answer(TERMS)
    assert rig.tick() == SendAction(Action.MOVE_FORWARD)
    rig.runner.on_query_answer(TERMS)  # the first request's late answer: ignored
    assert rig.tick(0.7) is None
    # Never the action again: a STOP (not a step) learns where the robot is.
    assert rig.tick(0.2) == SendAction(Action.STOP, counted=False)
    assert rig.runner.steps == 1 and rig.runner.retries == 2
    rig.answer(300)
    rig.frame(300, x=0.25)
    assert rig.tick() == SendAction(Action.TURN_LEFT), "the goal goes on from that frame"
    # Nothing answers at all: a STOP every action_retry, the error at step_timeout.
    assert rig.tick(0.9) == SendAction(Action.STOP, counted=False)
    assert rig.tick(0.9) == SendAction(Action.STOP, counted=False)
    assert rig.tick(0.3) == Finish(GoalOutcome.ERROR, "no answer from sim/step in time")


@pytest.mark.parametrize("waiting", ["query", "action", "frame"])
def test_cancel_while_waiting_ends_the_goal_cancelled(waiting: str) -> None:
    rig = Rig([Action.MOVE_FORWARD, Action.STOP])
    rig.frame(100)
    assert isinstance(rig.tick(), SendQuery)
    if waiting != "query":
        rig.runner.on_query_answer(TERMS)
        assert rig.tick() == SendAction(Action.MOVE_FORWARD)
    if waiting == "frame":
        rig.answer(200)
        assert rig.tick() is None and rig.runner.waiting_for == 200 * MS
    rig.runner.cancel()
    assert rig.tick() == Finish(GoalOutcome.CANCELLED, "cancelled by request")
    rig.frame(200)
    rig.runner.on_query_answer(TERMS)
    assert rig.tick(5.0) is None and rig.runner.outcome is GoalOutcome.CANCELLED


def test_refusals_and_the_step_budget() -> None:
    rig = Rig([Action.MOVE_FORWARD])
    rig.frame(100)
    rig.start()
    rig.runner.on_step_answer(StepAnswer(False, "busy"))
    assert rig.tick() == Finish(GoalOutcome.ERROR, "sim/step refused: busy")

    rig = Rig([Action.MOVE_FORWARD])
    rig.tick()
    rig.runner.on_query_answer(QueryAnswer(False, "junk goal"))
    assert rig.tick() == Finish(GoalOutcome.ERROR, "memory refused the goal: junk goal")

    rig = Rig([Action.MOVE_FORWARD])
    rig.frame(100)
    rig.tick()
    rig.runner.on_query_answer(QueryAnswer(True, "'zorb' is unknown to every layer",
                                           ("zorb",), ("goal",), (), False))
    assert rig.tick() == SendAction(Action.MOVE_FORWARD) and not rig.runner.known
    assert any("unknown to every synonym layer" in w for w in rig.log.warnings)
    rig.answer(200)
    rig.frame(200)
    assert rig.tick() == Finish(GoalOutcome.STEP_BUDGET_EXHAUSTED,
                                "no STOP within the step budget")


def test_no_camera_info_is_an_error_at_the_sync_timeout() -> None:
    rig = Rig([Action.STOP], camera=False)
    rig.frame(100)
    assert rig.start() is None
    assert rig.tick(1.1) == Finish(GoalOutcome.ERROR, "no valid camera/camera_info received")


def test_buffer_evicts_by_arrival_and_keeps_the_awaited_frame() -> None:
    log = Log()
    frames = FrameSync(log, capacity=3)
    frames.action_answered(1000)
    for stamp in (1000, 9000, 8000, 2000):  # 2000: a new timeline's small stamp
        frames.add_pose(stamp, CameraPose(0.0, 0.0, 0.0, 0.0))
        frames.add_detections(stamp, [])
    assert frames.complete(1000) and not frames.complete(9000)
    assert frames.complete(2000) and frames.complete(8000)
    with pytest.raises(ValueError):
        FrameSync(log, capacity=1)


def test_far_future_inputs_are_refused_and_cannot_poison_later_ones() -> None:
    log = Log()
    frames = FrameSync(log, max_future_ns=2 * NS)
    clock = 10 * NS
    far = clock + 10**6 * NS
    assert not frames.add_part("memory", far, clock)
    assert not frames.add_pose(far, CameraPose(0.0, 0.0, 0.0, 0.0), clock)
    assert not frames.add_detections(far, [], clock)
    assert [r for r, _ in log.drops] == ["future_stamp"] * 3
    assert frames.add_part("memory", clock + NS, clock)  # within max_future: taken
    # One let in while the clock was unknown (0) is forgotten once the clock is known.
    assert frames.add_part("map", far, 0)
    assert frames.add_part("map", clock, clock) and frames.behind(clock) == ["frontiers"]
    assert any("ahead of the node's clock" in w for w in log.warnings)
    # Without max_future_ns the stamps are taken as before.
    assert FrameSync(log).add_part("map", far, clock)
    with pytest.raises(ValueError):
        FrameSync(log, max_future_ns=0)


def test_camera_pose_from_the_optical_frame() -> None:
    pose = CameraPose.from_matrix(camera_pose_matrix(1.5, -2.0, 2.0, 0.88, math.radians(-30)))
    assert (pose.x, pose.y) == pytest.approx((1.5, -2.0))
    assert pose.yaw == pytest.approx(2.0) and pose.tilt == pytest.approx(math.radians(-30))


def test_timeouts_must_be_positive() -> None:
    with pytest.raises(ValueError):
        RunnerConfig(sync_timeout=0.0)


POSE = CameraPose(0.0, 0.0, 0.0, 0.0)
DET = Detection("cup", 0.9, (0, 0, 4, 4))


def test_detections_and_images_join_the_nearest_frame_within_the_slop() -> None:
    log = Log()
    frames = FrameSync(log, slop_ns=30 * MS)
    frames.set_camera(8, 8)
    frames.action_answered(1000 * MS)
    for k in range(4):
        frames.add_pose(1000 * MS + k * 200 * MS, POSE)
    rgb = np.zeros((8, 8, 3), np.uint8)
    # Colour 10-30 ms off the depth (pose) stamps; detections of frame 1 arrive last (late).
    assert frames.add_rgb(1000 * MS - 20 * MS, rgb)  # before the floor, within the slop
    frames.add_detections(1000 * MS - 20 * MS, [DET])
    frames.add_detections(1400 * MS + 12 * MS, [])
    frames.add_detections(1600 * MS + 31 * MS, [DET])  # beyond the slop: no frame's
    assert frames.complete(1000 * MS) and not frames.complete(1200 * MS)
    assert frames.complete(1400 * MS) and not frames.complete(1600 * MS)
    assert frames.percept(1000 * MS, False).detections == (DET,)
    assert frames.percept(1000 * MS, False).rgb is rgb
    assert frames.percept(1400 * MS, False).rgb is None
    frames.add_detections(1200 * MS + 25 * MS, [DET])
    assert frames.complete(1200 * MS) and frames.next_complete_after(1000 * MS) == 1200 * MS
    assert not log.drops


def test_detections_after_the_newest_frame_wait_for_the_next_pose() -> None:
    frames = FrameSync(Log(), slop_ns=30 * MS)
    frames.add_pose(1000 * MS, POSE)
    frames.add_detections(1020 * MS, [DET])  # a pose at 1033 ms would be nearer
    assert not frames.complete(1000 * MS)
    frames.add_pose(1033 * MS, POSE)
    assert frames.complete(1033 * MS) and not frames.complete(1000 * MS)
    frames.add_pose(1066 * MS, POSE)
    frames.add_detections(1047 * MS, [])  # nearer to 1033, already joined: the nearest
    assert not frames.complete(1066 * MS)


def test_inputs_older_than_the_floor_by_more_than_the_slop_are_stale() -> None:
    log = Log()
    frames = FrameSync(log, slop_ns=30 * MS)
    frames.action_answered(1000 * MS)
    frames.action_answered(2000 * MS)
    assert frames.add_detections(1980 * MS, [])  # of the floor's frame
    assert not frames.add_detections(1960 * MS, [])  # taken while the action ran
    assert not frames.add_detections(960 * MS, []) and log.reasons() == ["stale_frame"]
    with pytest.raises(ValueError):
        FrameSync(log, slop_ns=-1)
