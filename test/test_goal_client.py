"""``oval_goal``'s argument parsing, formatting and exit codes, without a ROS context."""

from __future__ import annotations

import io
from types import SimpleNamespace

import pytest

from oval_ros.mission.goal_client import (
    EXIT_INTERRUPTED,
    EXIT_OTHER,
    EXIT_STOPPED,
    GoalArgs,
    ProgressPrinter,
    Report,
    exit_code,
    format_progress,
    format_result,
    normalise_namespace,
    parse_args,
)


def test_defaults_and_every_option() -> None:
    assert parse_args(["the red cup"]) == GoalArgs("the red cup")
    args = parse_args(["cup", "--synonym", "mug", "--synonym", "beaker", "--group", "flat-0",
                       "--via", "service", "--timeout", "12.5", "--namespace", "robot1/"])
    assert args == GoalArgs("cup", ("mug", "beaker"), "flat-0", "service", 12.5, "/robot1")


@pytest.mark.parametrize("argv", [
    [], ["  "], ["cup", "--via", "topic"], ["cup", "--timeout", "0"],
    ["cup", "--timeout", "nan"], ["cup", "--timeout", "-3"], ["cup", "--namespace", "1robot"],
    ["cup", "--namespace", "a//b"], ["cup", "--namespace", "a b"],
])
def test_usage_errors_exit_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        parse_args(argv)
    assert info.value.code == 2
    assert "usage" in capsys.readouterr().err


@pytest.mark.parametrize(("text", "expected"), [
    ("", "/"), ("/", "/"), ("robot1", "/robot1"), ("/robot1/", "/robot1"),
    ("fleet/robot_2", "/fleet/robot_2"),
])
def test_namespaces(text: str, expected: str) -> None:
    assert normalise_namespace(text) == expected


def feedback(**fields: object) -> SimpleNamespace:
    base = dict(state=4, state_name="exploring", steps=17, path_length=2.345,
                candidates_tried=1, frontiers_tried=3, terms=["bathtub", "tub"],
                term_sources=["lexicon"], goal_known=True)
    base.update(fields)
    return SimpleNamespace(**base)


def test_report_reads_feedback_and_result_alike() -> None:
    report = Report.of(feedback())
    assert (report.state_name, report.steps, report.candidates_tried) == ("exploring", 17, 1)
    assert report.outcome == "" and not report.memory_used  # absent from a feedback
    result = Report.of(SimpleNamespace(outcome="stopped", steps=40, path_length=5.0,
                                       memory_used=True, message="STOP (verified)"))
    assert (result.outcome, result.steps, result.memory_used) == ("stopped", 40, True)
    assert result.terms == [] and result.state_name == ""


def test_progress_line() -> None:
    line = format_progress(Report.of(feedback()), with_terms=True)
    assert line == ("[exploring] 17 steps, 2.35 m, candidates tried 1, frontiers tried 3; "
                    "understood as: bathtub, tub (lexicon)")
    assert "understood" not in format_progress(Report.of(feedback()), with_terms=False)
    unknown = Report.of(feedback(terms=["zorbl"], term_sources=[], goal_known=False))
    assert format_progress(unknown, True).endswith(
        "understood as: zorbl (unknown to every layer: searched for as typed)")
    several = Report.of(feedback(term_sources=["lexicon", "wordnet skipped: lexicon answered"]))
    assert format_progress(several, True).endswith(
        "understood as: bathtub, tub (lexicon; wordnet skipped: lexicon answered)")


def test_result_line() -> None:
    report = Report.of(SimpleNamespace(outcome="step_budget_exhausted", steps=8,
                                       path_length=0.5, candidates_tried=0,
                                       frontiers_tried=2, memory_used=False,
                                       message="no STOP within the step budget", terms=[]))
    assert format_result(report) == (
        "result: step_budget_exhausted; 8 steps, 0.50 m, candidates tried 0, frontiers "
        "tried 2, memory used no; no STOP within the step budget")
    assert format_result(Report()).startswith("result: unknown; 0 steps")


def test_printer_shows_terms_once_they_are_known() -> None:
    out = io.StringIO()
    printer = ProgressPrinter(out)
    printer.progress(Report.of(feedback(terms=[], term_sources=[])))
    printer.progress(Report.of(feedback(steps=18)))
    printer.progress(Report.of(feedback(steps=19)))
    printer.result(Report(outcome="cancelled", steps=19))
    lines = out.getvalue().splitlines()
    assert len(lines) == 4
    assert ["understood as" in line for line in lines[:3]] == [False, True, False]
    assert lines[3].startswith("result: cancelled; 19 steps")


def test_printer_names_an_ambiguous_resolution_once() -> None:
    out = io.StringIO()
    printer = ProgressPrinter(out)
    ambiguous = {"terms": ["tv", "screen", "bathtub"], "competing_concepts": ["tv", "bathtub"]}
    printer.progress(Report.of(feedback(terms=[], term_sources=[])))
    printer.progress(Report.of(feedback(**ambiguous)))
    printer.progress(Report.of(feedback(steps=18, **ambiguous)))
    printer.result(Report.of(SimpleNamespace(outcome="stopped", **ambiguous)))
    lines = out.getvalue().splitlines()
    assert len(lines) == 5
    assert [line.startswith("ambiguous between") for line in lines] == [
        False, True, False, False, False]
    assert lines[1].startswith("ambiguous between tv and bathtub: searching for all of them")
    plain = io.StringIO()
    ProgressPrinter(plain).progress(Report.of(feedback(competing_concepts=[])))
    assert "ambiguous" not in plain.getvalue()


@pytest.mark.parametrize(("outcome", "interrupted", "code"), [
    ("stopped", False, EXIT_STOPPED), ("stopped", True, EXIT_STOPPED),
    ("cancelled", True, EXIT_INTERRUPTED), ("cancelled", False, EXIT_OTHER),
    ("step_budget_exhausted", False, EXIT_OTHER), ("error", True, EXIT_OTHER),
])
def test_exit_codes(outcome: str, interrupted: bool, code: int) -> None:
    assert exit_code(outcome, interrupted) == code
