"""A GoalReport into NavigationStatus, FindObject feedback and result; markers; service
answers into the goal runner's (messages only, no ROS context)."""

from __future__ import annotations

from builtin_interfaces.msg import Time
from oval_interfaces.action import FindObject
from oval_interfaces.msg import NavigationStatus
from oval_interfaces.srv import ExecuteAction, QueryMemory
from std_msgs.msg import Header
from visualization_msgs.msg import Marker

from oval_ros.navigation.goal_report import STATE_NAMES, GoalReport
from oval_ros.navigation.goal_runner import QueryAnswer, StepAnswer
from oval_ros.navigation.percept import Target, TargetKind
from oval_ros.ros_convert import (
    STATE_NUMBERS,
    goal_markers,
    query_answer,
    report_to_msg,
    step_answer,
)

REPORT = GoalReport(state="done", message="found it", outcome="stopped", goal_id="g1",
                    goal="a cup", steps=9, path_length=2.5, candidates_tried=1,
                    frontiers_tried=4, memory_used=True, terms=("cup", "mug"),
                    term_sources=("parsed", "lexicon"), modifiers=("green",), goal_known=True,
                    competing_concepts=("cup", "vase"))


def test_state_numbers_are_the_message_constants() -> None:
    assert [STATE_NUMBERS[n] for n in STATE_NAMES] == [
        NavigationStatus.STATE_IDLE, NavigationStatus.STATE_LOOKING_AROUND,
        NavigationStatus.STATE_GOING_TO_CANDIDATE, NavigationStatus.STATE_VERIFYING,
        NavigationStatus.STATE_EXPLORING, NavigationStatus.STATE_RANDOM_WALK,
        NavigationStatus.STATE_DONE, NavigationStatus.STATE_SEARCHING]


def test_every_field_of_the_three_messages_comes_from_the_report() -> None:
    for cls in (NavigationStatus, FindObject.Feedback, FindObject.Result):
        msg = report_to_msg(REPORT, cls)
        for name in cls.get_fields_and_field_types():
            if name == "header":
                continue  # the publisher's
            assert getattr(msg, name) != getattr(cls(), name), (cls.__name__, name)
    status = report_to_msg(REPORT, NavigationStatus)
    assert (status.state, status.state_name, status.terms) == (
        NavigationStatus.STATE_DONE, "done", ["cup", "mug"])
    assert status.competing_concepts == ["cup", "vase"]
    result = report_to_msg(REPORT, FindObject.Result)
    assert result.stopped and result.outcome == "stopped" and result.message == "found it"
    feedback = report_to_msg(GoalReport(state="exploring", steps=3), FindObject.Feedback)
    assert (feedback.state, feedback.state_name, feedback.steps) == (
        NavigationStatus.STATE_EXPLORING, "exploring", 3)


def test_markers_of_a_path_and_a_target() -> None:
    header = Header(frame_id="map")
    only_clear = goal_markers(header, None, ((0.0, 0.0),))
    assert [m.action for m in only_clear.markers] == [Marker.DELETEALL]
    target = Target(TargetKind.FRONTIER, (1.0, 2.0), label="frontier")
    markers = goal_markers(header, target, ((0.0, 0.0), (1.0, 2.0))).markers
    assert [m.ns for m in markers] == ["", "path", "target"]
    assert [(p.x, p.y) for p in markers[1].points] == [(0.0, 0.0), (1.0, 2.0)]
    assert (markers[2].pose.position.x, markers[2].color.b, markers[2].text) == (
        1.0, 1.0, "frontier")


def test_service_answers_for_the_runner() -> None:
    assert query_answer(None) == QueryAnswer(False, "memory/query failed without an answer")
    response = QueryMemory.Response(success=True, message="ok", terms=["cup"],
                                    synonym_sources=["parsed"], modifiers=["green"],
                                    known=True, competing=["cup", "vase"])
    assert query_answer(response) == QueryAnswer(True, "ok", ("cup",), ("parsed",),
                                                 ("green",), True, ("cup", "vase"))
    assert step_answer(None) == StepAnswer(False, "the call failed without an answer")
    step = ExecuteAction.Response(success=True, message="", collided=True,
                                  stamp=Time(sec=2, nanosec=5))
    assert step_answer(step) == StepAnswer(True, "", True, 2_000_000_005)
