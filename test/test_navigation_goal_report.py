"""GoalReport from a goal runner, without ROS: before, during and after the episode."""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest

from oval_ros.navigation.goal_report import STATE_NAMES, GoalReport, report_of, state_of
from oval_ros.navigation.percept import EndReason, EpisodeOutcome, Target, TargetKind

TARGET = Target(TargetKind.CANDIDATE, (1.0, 2.0), 7, "cup")


@dataclass
class FakeAgent:
    phase: str = "exploring"

    def progress(self) -> tuple[str, Target | None, int, int]:
        return self.phase, TARGET, 2, 3

    def current_path(self) -> list[tuple[float, float]]:
        return [(0.0, 0.0), (1.0, 2.0)]


@dataclass
class FakeRun:
    outcome: EpisodeOutcome | None = None


@dataclass
class FakeRunner:
    goal_id: str = "g1"
    text: str = "a cup"
    steps: int = 5
    path_length: float = 1.25
    terms: list[str] = field(default_factory=lambda: ["cup", "mug"])
    term_sources: list[str] = field(default_factory=lambda: ["parsed", "lexicon"])
    modifiers: list[str] = field(default_factory=lambda: ["green"])
    known: bool = True
    competing: list[str] = field(default_factory=list)
    run: FakeRun | None = None
    agent: FakeAgent | None = None


def test_before_the_goal_is_resolved_it_is_idle_with_its_text() -> None:
    report = report_of(FakeRunner(terms=[], term_sources=[], modifiers=[], known=False))
    assert (report.state, report.goal_id, report.goal, report.steps) == ("idle", "g1",
                                                                          "a cup", 5)
    assert report.terms == () and not report.goal_known and report.path is None
    assert (report.candidates_tried, report.frontiers_tried, report.memory_used) == (0, 0,
                                                                                     False)


def test_a_running_episode_reports_its_progress_and_markers() -> None:
    runner = FakeRunner(run=FakeRun(), agent=FakeAgent("verifying"))
    report = report_of(runner)
    assert report.state == "verifying" and report.outcome == "" and not report.stopped
    assert (report.candidates_tried, report.frontiers_tried) == (2, 3)
    assert report.target == TARGET and report.path == ((0.0, 0.0), (1.0, 2.0))
    assert (report.terms, report.term_sources, report.modifiers, report.goal_known) == (
        ("cup", "mug"), ("parsed", "lexicon"), ("green",), True)
    runner.terms.append("beaker")  # the report is a copy
    assert report.terms == ("cup", "mug")


def test_an_ended_episode_reports_its_own_account() -> None:
    outcome = EpisodeOutcome(True, EndReason.VERIFIED, 9, 1, 4, True, TARGET)
    runner = FakeRunner(run=FakeRun(outcome), agent=FakeAgent())
    report = report_of(runner, "found it", "stopped")
    assert (report.state, report.message, report.outcome, report.stopped) == (
        "done", "found it", "stopped", True)
    assert (report.steps, report.candidates_tried, report.frontiers_tried,
            report.memory_used) == (9, 1, 4, True)
    assert report.path is None and report.target is None  # no markers once over


def test_a_goal_ended_while_running_keeps_its_progress() -> None:
    report = report_of(FakeRunner(run=FakeRun(), agent=FakeAgent()), "cancelled", "cancelled")
    assert report.state == "done" and not report.stopped
    assert (report.candidates_tried, report.frontiers_tried) == (2, 3)


def test_state_names_and_unknown_phases() -> None:
    assert STATE_NAMES[0] == "idle" and "done" in STATE_NAMES
    assert state_of(FakeRunner(agent=FakeAgent("random_walk"))) == "random_walk"
    assert state_of(FakeRunner(agent=FakeAgent("searching"))) == "searching"
    assert state_of(FakeRunner(agent=FakeAgent("daydreaming"))) == "idle"
    with pytest.raises(ValueError, match="unknown state"):
        GoalReport(state="daydreaming")
    assert GoalReport(message="idle") == GoalReport(state="idle", message="idle")
