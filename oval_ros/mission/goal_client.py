"""``oval_goal``: send one open-vocabulary goal to the navigation node and follow it.

For a machine without the ``ros2`` command line. By default the goal goes through the
``navigation/find_object`` action (feedback, result, cancel); ``--via service`` uses
``navigation/request_goal``, follows ``navigation/status`` and cancels with
``navigation/cancel``. One progress line is printed per feedback (or status), then the
result. Ctrl-C cancels the goal and waits for its cancelled result before exiting.

Exit status: 0 the robot stopped (it believes it found the object), 1 any other outcome
(or ``--timeout`` passed), 2 refused or no server, 130 cancelled by Ctrl-C.

The parsing and formatting below import no ROS (unit-tested on their own); the ROS side
is imported only when a goal is sent. Domain, discovery range and RMW come from the
environment (ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE, ...), as for any ROS program.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, TextIO

EXIT_STOPPED = 0
EXIT_OTHER = 1
EXIT_REFUSED = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as shells report a Ctrl-C

# Longest wait for the goal server to appear (discovery on a busy machine takes seconds).
SERVER_WAIT_S = 30.0
# Longest wait for the result once a cancel was requested (one step plus its frame).
CANCEL_WAIT_S = 60.0

# One namespace segment: what ROS 2 allows in a name (REP 144 / rcl's validation).
_NAMESPACE = re.compile(r"(/?[A-Za-z_][A-Za-z0-9_]*)+/?|/")


@dataclass(frozen=True)
class GoalArgs:
    """What the command line asked for."""

    goal: str
    synonyms: tuple[str, ...] = ()
    group: str = ""
    via: str = "action"
    timeout: float | None = None  # seconds the goal may run before it is cancelled
    namespace: str = "/"  # absolute, as a node namespace


def normalise_namespace(text: str) -> str:
    """``robot1``, ``/robot1/`` → ``/robot1``; ``""`` → ``/``; ValueError if not a name."""
    text = text.strip()
    if not text:
        return "/"
    if not _NAMESPACE.fullmatch(text) or "//" in text:
        raise ValueError(f"not a ROS namespace: {text!r}")
    return "/" + text.strip("/") if text != "/" else "/"


def parse_args(argv: Sequence[str] | None) -> GoalArgs:
    """Command-line options (argparse exits with status 2 on a usage error)."""
    p = argparse.ArgumentParser(
        prog="oval_goal",
        description="Ask the OVAL navigation node to find one open-vocabulary object and "
        "follow it to its end. Ctrl-C cancels the goal. Exit status: 0 stopped (the robot "
        "believes it found it), 1 other outcomes, 2 refused or no server, 130 cancelled "
        "by Ctrl-C.")
    p.add_argument("goal", help='the object, as a person types it ("the red cup")')
    p.add_argument("--synonym", action="append", default=[], metavar="WORD",
                   help="an extra synonym to search for (repeatable)")
    p.add_argument("--group", default="",
                   help="episode group (scene/floor); default: the current group")
    p.add_argument("--via", choices=("action", "service"), default="action",
                   help="navigation/find_object action (default) or the "
                   "navigation/request_goal service + navigation/status")
    p.add_argument("--timeout", type=float, default=None, metavar="S",
                   help="cancel the goal after S seconds (default: no limit)")
    p.add_argument("--namespace", default="", metavar="NS",
                   help="namespace of the navigation node (default: none)")
    a = p.parse_args(None if argv is None else list(argv))
    if not a.goal.strip():
        p.error("the goal is empty")
    if a.timeout is not None and not (math.isfinite(a.timeout) and a.timeout > 0):
        p.error("--timeout must be a positive number of seconds")
    try:
        namespace = normalise_namespace(a.namespace)
    except ValueError as err:
        p.error(f"--namespace: {err}")
    return GoalArgs(a.goal, tuple(a.synonym), a.group, a.via, a.timeout, namespace)


@dataclass
class Report:
    """A feedback, a status or a result, read the same way (all share these fields)."""

    state_name: str = ""
    steps: int = 0
    path_length: float = 0.0
    candidates_tried: int = 0
    frontiers_tried: int = 0
    terms: list[str] = field(default_factory=list)
    term_sources: list[str] = field(default_factory=list)
    goal_known: bool = False
    competing_concepts: list[str] = field(default_factory=list)
    outcome: str = ""
    message: str = ""
    memory_used: bool = False

    @classmethod
    def of(cls, msg: Any) -> Report:
        """From a FindObject feedback or result, or a NavigationStatus (absent fields: the
        defaults)."""
        return cls(
            state_name=str(getattr(msg, "state_name", "")),
            steps=int(getattr(msg, "steps", 0)),
            path_length=float(getattr(msg, "path_length", 0.0)),
            candidates_tried=int(getattr(msg, "candidates_tried", 0)),
            frontiers_tried=int(getattr(msg, "frontiers_tried", 0)),
            terms=[str(t) for t in getattr(msg, "terms", [])],
            term_sources=[str(s) for s in getattr(msg, "term_sources", [])],
            goal_known=bool(getattr(msg, "goal_known", False)),
            competing_concepts=[str(c) for c in getattr(msg, "competing_concepts", [])],
            outcome=str(getattr(msg, "outcome", "")),
            message=str(getattr(msg, "message", "")),
            memory_used=bool(getattr(msg, "memory_used", False)),
        )


def format_terms(report: Report) -> str:
    """``bathtub, tub (lexicon)``: the terms searched for, then the layers behind them
    (the memory node's notes, not one per term), or a note when no layer knew the goal."""
    text = ", ".join(report.terms)
    if not report.goal_known:
        return f"{text} (unknown to every layer: searched for as typed)"
    return f"{text} ({'; '.join(report.term_sources)})" if report.term_sources else text


def format_ambiguity(report: Report) -> str:
    """The line of an ambiguous resolution ("" when the goal resolved to one concept)."""
    c = report.competing_concepts
    if len(c) < 2:
        return ""
    return (f"ambiguous between {', '.join(c[:-1])} and {c[-1]}: searching for all of them; "
            "a STOP needs the goal's own evidence")


def format_progress(report: Report, with_terms: bool) -> str:
    """One progress line: state, steps, path length, what was tried (and the terms)."""
    line = (f"[{report.state_name or '?'}] {report.steps} steps, {report.path_length:.2f} m, "
            f"candidates tried {report.candidates_tried}, frontiers tried "
            f"{report.frontiers_tried}")
    if with_terms and report.terms:
        line += f"; understood as: {format_terms(report)}"
    return line


def format_result(report: Report) -> str:
    """The result line: outcome first, then the figures and the node's message."""
    line = (f"result: {report.outcome or 'unknown'}; {report.steps} steps, "
            f"{report.path_length:.2f} m, candidates tried {report.candidates_tried}, "
            f"frontiers tried {report.frontiers_tried}, memory used "
            f"{'yes' if report.memory_used else 'no'}")
    if report.message:
        line += f"; {report.message}"
    if report.terms:
        line += f"; understood as: {format_terms(report)}"
    return line


def exit_code(outcome: str, interrupted: bool) -> int:
    """0 stopped, 130 cancelled after our Ctrl-C, 1 anything else."""
    if outcome == "stopped":
        return EXIT_STOPPED
    if interrupted and outcome == "cancelled":
        return EXIT_INTERRUPTED
    return EXIT_OTHER


class ProgressPrinter:
    """Prints one line per report; the resolved terms once, on the first line that has
    them (they do not change during a goal), and an ambiguous resolution's line once."""

    def __init__(self, out: TextIO) -> None:
        self._out = out
        self._terms_shown = False
        self._ambiguity_shown = False

    def progress(self, report: Report) -> None:
        """A progress line for a feedback / status."""
        show = not self._terms_shown and bool(report.terms)
        self._terms_shown |= show
        self._ambiguity(report)
        print(format_progress(report, show), file=self._out, flush=True)

    def result(self, report: Report) -> None:
        """The result line."""
        self._ambiguity(report)
        print(format_result(report), file=self._out, flush=True)

    def _ambiguity(self, report: Report) -> None:
        line = "" if self._ambiguity_shown else format_ambiguity(report)
        if line:
            self._ambiguity_shown = True
            print(line, file=self._out, flush=True)


# -- the ROS side -------------------------------------------------------------------------
class _Session:
    """An rclpy node on its own Context, spun by this command alone."""

    def __init__(self, namespace: str) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        self.context = Context()
        # Ctrl-C stays Python's KeyboardInterrupt, which this command turns into a cancel.
        rclpy.init(args=[], context=self.context,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(f"oval_goal_{os.getpid()}", namespace=namespace,
                                      context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, predicate: Callable[[], bool], timeout: float | None) -> bool:
        """Spin until ``predicate`` holds (True) or ``timeout`` seconds pass (False)."""
        deadline = math.inf if timeout is None else time.monotonic() + timeout
        while not predicate():
            if time.monotonic() >= deadline:
                return False
            self.executor.spin_once(timeout_sec=0.1)
        return True

    def close(self) -> None:
        """Destroy the node and shut the context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def _server_wait(args: GoalArgs) -> float:
    return SERVER_WAIT_S if args.timeout is None else min(SERVER_WAIT_S, args.timeout)


def _refused(text: str) -> int:
    print(f"oval_goal: {text}", file=sys.stderr, flush=True)
    return EXIT_REFUSED


def _via_action(session: _Session, args: GoalArgs, printer: ProgressPrinter) -> int:
    from oval_interfaces.action import FindObject
    from rclpy.action import ActionClient

    client = ActionClient(session.node, FindObject, "navigation/find_object")
    name = session.node.resolve_service_name("navigation/find_object")
    if not session.spin_until(client.server_is_ready, _server_wait(args)):
        return _refused(f"no action server {name} (is the navigation node running on "
                        f"ROS_DOMAIN_ID {os.environ.get('ROS_DOMAIN_ID', '0')}?)")
    sent = client.send_goal_async(
        FindObject.Goal(goal=args.goal, synonyms=list(args.synonyms), group=args.group),
        feedback_callback=lambda m: printer.progress(Report.of(m.feedback)))
    if not session.spin_until(sent.done, _server_wait(args)):
        return _refused(f"{name} did not answer the goal request")
    handle = sent.result()
    if handle is None or not handle.accepted:
        return _refused(f"goal {args.goal!r} rejected by {name}: busy with another goal, or "
                        "an empty, junk or unprintable goal (the navigation log says which)")
    print(f"goal {args.goal!r} accepted by {name}", flush=True)
    result = handle.get_result_async()
    interrupted = False
    try:
        finished = session.spin_until(result.done, args.timeout)
    except KeyboardInterrupt:
        interrupted, finished = True, False
    if not finished:
        print("cancelling the goal" + (" (Ctrl-C)" if interrupted else " (--timeout)"),
              flush=True)
        handle.cancel_goal_async()
        try:
            if not session.spin_until(result.done, CANCEL_WAIT_S):
                print("oval_goal: no result after the cancel", file=sys.stderr, flush=True)
                return EXIT_INTERRUPTED if interrupted else EXIT_OTHER
        except KeyboardInterrupt:  # a second Ctrl-C: stop waiting
            return EXIT_INTERRUPTED
    report = Report.of(result.result().result)
    printer.result(report)
    return exit_code(report.outcome, interrupted)


def _via_service(session: _Session, args: GoalArgs, printer: ProgressPrinter) -> int:
    from oval_interfaces.msg import NavigationStatus
    from oval_interfaces.srv import RequestGoal
    from std_srvs.srv import Trigger

    from oval_ros import qos

    statuses: list[NavigationStatus] = []
    node = session.node
    node.create_subscription(NavigationStatus, "navigation/status", statuses.append,
                             qos.LATCHED)
    request = node.create_client(RequestGoal, "navigation/request_goal")
    cancel = node.create_client(Trigger, "navigation/cancel")
    if not session.spin_until(request.service_is_ready, _server_wait(args)):
        return _refused(f"no service {request.srv_name} (is the navigation node running on "
                        f"ROS_DOMAIN_ID {os.environ.get('ROS_DOMAIN_ID', '0')}?)")
    answer_future = request.call_async(RequestGoal.Request(
        goal=args.goal, synonyms=list(args.synonyms), group=args.group))
    if not session.spin_until(answer_future.done, _server_wait(args)):
        return _refused(f"{request.srv_name} did not answer")
    answer = answer_future.result()
    if answer is None or not answer.accepted:
        return _refused(f"goal {args.goal!r} refused: "
                        f"{answer.reason if answer else 'no answer'}")
    print(f"goal {args.goal!r} accepted as {answer.goal_id}", flush=True)
    seen = 0  # statuses already printed (the latched one may be an older goal's)
    final: list[NavigationStatus] = []

    def follow() -> bool:
        nonlocal seen
        for msg in statuses[seen:]:
            if msg.goal_id != answer.goal_id:
                continue
            if msg.state == NavigationStatus.STATE_DONE:
                final.append(msg)
                break
            printer.progress(Report.of(msg))
        seen = len(statuses)
        return bool(final)

    interrupted = False
    try:
        finished = session.spin_until(follow, args.timeout)
    except KeyboardInterrupt:
        interrupted, finished = True, False
    if not finished:
        print("cancelling the goal" + (" (Ctrl-C)" if interrupted else " (--timeout)"),
              flush=True)
        cancel.call_async(Trigger.Request())
        try:
            if not session.spin_until(follow, CANCEL_WAIT_S):
                print("oval_goal: no final status after the cancel", file=sys.stderr,
                      flush=True)
                return EXIT_INTERRUPTED if interrupted else EXIT_OTHER
        except KeyboardInterrupt:
            return EXIT_INTERRUPTED
    report = Report.of(final[0])
    printer.result(report)
    return exit_code(report.outcome, interrupted)


def send_goal(args: GoalArgs, out: TextIO = sys.stdout) -> int:
    """Send the goal, follow it to its end; the exit status."""
    session: _Session | None = None
    try:
        session = _Session(args.namespace)
        follow = _via_action if args.via == "action" else _via_service
        return follow(session, args, ProgressPrinter(out))
    except KeyboardInterrupt:  # before the goal was accepted: nothing to cancel
        return EXIT_INTERRUPTED
    finally:
        if session is not None:
            session.close()


def main(argv: list[str] | None = None) -> None:
    """Entry point of ``oval_goal`` (``ros2 run oval_ros oval_goal``)."""
    sys.exit(send_goal(parse_args(sys.argv[1:] if argv is None else argv)))
