"""What the navigation node reports of a goal: one record for status, feedback and result.

:class:`GoalReport` holds every field that ``navigation/status``, the FindObject feedback
and the FindObject result carry (each message takes the ones it has; the adapter turns the
state name into the message's ``STATE_*`` number). :func:`report_of` builds it from the goal
runner: the episode's own account once it is over, its progress while it runs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from oval_ros.navigation.percept import EpisodeOutcome, Target

# The agent's phases as status states, in the messages' STATE_* order; "done" only ends a
# goal.
STATE_NAMES = ("idle", "looking_around", "going_to_candidate", "verifying", "exploring",
               "random_walk", "done", "searching")


class AgentView(Protocol):
    """What a report reads of a running agent (:class:`~oval_ros.navigation.agent.OvalAgent`)."""

    @property
    def phase(self) -> str: ...

    def progress(self) -> tuple[str, Target | None, int, int]: ...

    def current_path(self) -> list[tuple[float, float]]: ...


class RunView(Protocol):
    """What a report reads of an episode (:class:`~oval_ros.navigation.agent.AgentRun`)."""

    @property
    def outcome(self) -> EpisodeOutcome | None: ...


class RunnerView(Protocol):
    """What a report reads of a goal (:class:`~oval_ros.navigation.goal_runner.GoalRunner`)."""

    @property
    def goal_id(self) -> str: ...

    @property
    def text(self) -> str: ...

    @property
    def steps(self) -> int: ...

    @property
    def path_length(self) -> float: ...

    @property
    def terms(self) -> list[str]: ...

    @property
    def term_sources(self) -> list[str]: ...

    @property
    def modifiers(self) -> list[str]: ...

    @property
    def known(self) -> bool: ...

    @property
    def competing(self) -> list[str]: ...

    @property
    def run(self) -> RunView | None: ...

    @property
    def agent(self) -> AgentView | None: ...


@dataclass(frozen=True)
class GoalReport:
    """A goal's state and counters as the messages carry them (no goal: the defaults)."""

    state: str = "idle"  # one of STATE_NAMES
    message: str = ""
    outcome: str = ""  # "" until the goal ends (GoalOutcome's value)
    goal_id: str = ""
    goal: str = ""
    steps: int = 0
    path_length: float = 0.0
    candidates_tried: int = 0
    frontiers_tried: int = 0
    memory_used: bool = False
    terms: tuple[str, ...] = ()
    term_sources: tuple[str, ...] = ()
    modifiers: tuple[str, ...] = ()
    goal_known: bool = False
    competing_concepts: tuple[str, ...] = ()  # an ambiguous resolution's, else empty
    # While the agent's episode runs: its current target and path (the markers); the path
    # is None otherwise.
    target: Target | None = None
    path: tuple[tuple[float, float], ...] | None = None

    def __post_init__(self) -> None:
        if self.state not in STATE_NAMES:
            raise ValueError(f"unknown state {self.state!r}; expected one of {STATE_NAMES}")

    @property
    def stopped(self) -> bool:
        """Whether the robot issued STOP (the result's ``stopped``)."""
        return self.outcome == "stopped"


def state_of(runner: RunnerView) -> str:
    """The goal's state: its agent's phase ("idle" before the goal is resolved)."""
    agent = runner.agent
    phase = agent.phase if agent is not None else "idle"
    return phase if phase in STATE_NAMES else "idle"


def report_of(runner: RunnerView, message: str = "", outcome: str = "") -> GoalReport:
    """The report of a goal: state "done" once ``outcome`` is given, else the agent's phase;
    the counters the episode's outcome gives once it is over, its progress while it runs."""
    candidates = frontiers = 0
    steps, memory_used = runner.steps, False
    target, path = None, None
    run, agent = runner.run, runner.agent
    if run is not None and run.outcome is not None:
        done = run.outcome
        steps, memory_used = done.steps, done.memory_used
        candidates, frontiers = done.candidates_tried, done.frontiers_tried
    elif agent is not None:
        _, target, candidates, frontiers = agent.progress()
        path = tuple(agent.current_path())
    return GoalReport(
        state="done" if outcome else state_of(runner), message=message, outcome=outcome,
        goal_id=runner.goal_id, goal=runner.text, steps=steps,
        path_length=float(runner.path_length), candidates_tried=candidates,
        frontiers_tried=frontiers, memory_used=memory_used, terms=tuple(runner.terms),
        term_sources=tuple(runner.term_sources), modifiers=tuple(runner.modifiers),
        goal_known=runner.known, competing_concepts=tuple(runner.competing), target=target,
        path=path)
