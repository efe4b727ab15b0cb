"""The navigation node's one acceptance rule for a new goal (service and action alike).

A goal is accepted when no other goal runs, when it survives the label checks and so does
what is left to search for once parsed (articles and requests stripped), and when every
synonym survives the label checks too. The answer is :data:`ACCEPTED` or the refusal reason
the node answers (the service's ``reason``; logged for the action).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from oval_ros.goals.labels import REASON_EMPTY, LabelCheck, LabelPreprocessor
from oval_ros.goals.parsing import parse_goal

ACCEPTED = "accepted"


@dataclass(frozen=True)
class RunningGoal:
    """The goal that keeps a new one out: its text and id."""

    text: str
    goal_id: str


def goal_check(labels: LabelPreprocessor, text: str,
               known: Callable[[str], bool]) -> LabelCheck:
    """The label check of the typed goal, then of its head once parsed (``known``: whether
    a normalised phrase is a lexicon term)."""
    check = labels.check(text)
    if check.label is None:
        return check
    head = parse_goal(text, known).head
    return labels.check(head) if head else LabelCheck(
        None, REASON_EMPTY, "nothing to search for once articles and requests are stripped")


def acceptance(labels: LabelPreprocessor, text: str, synonyms: Sequence[str],
               known: Callable[[str], bool], running: RunningGoal | None) -> str:
    """:data:`ACCEPTED`, or why the goal is refused (a running goal first)."""
    if running is not None:
        return (f"busy with goal {running.text!r} ({running.goal_id}); "
                "cancel it first (navigation/cancel or the action's cancel)")
    check = goal_check(labels, text, known)
    if check.label is None:
        return f"refused goal: {check.reason} {check.detail}".strip()
    if not all(labels.check(s).label for s in synonyms):
        return "refused: a synonym is empty, too long or not printable"
    return ACCEPTED
