"""One goal's lifecycle and the frame synchronisation of the navigation node (no ROS).

The navigation node is an adapter around two objects:

- :class:`FrameSync` (one per node) buffers what arrives about camera frames — detections,
  camera pose, optionally the colour image, each by stamp — and the stamp of the newest
  map, frontiers and memory publication, and builds the agent's :class:`Percept` of a frame.
  A frame is the camera pose's stamp (the depth image's); detections and the colour image,
  stamped with the colour image's stamp, join the frame whose stamp is nearest within the
  slop, whenever they arrive.
- :class:`GoalRunner` (one per goal) drives Algorithm 1 through plain calls: the adapter
  reports answers (:meth:`GoalRunner.on_query_answer`, :meth:`GoalRunner.on_step_answer`)
  and calls :meth:`GoalRunner.tick` after every event and on a timer; ``tick`` says what
  to do next (:class:`SendQuery`, :class:`SendAction`, :class:`Finish`) or None.

A goal's life: wait (``start_timeout``) until the memory's query service is there → ask it
for the goal's terms → pick the first frame (the newest complete one, or the frame the
memory reflects if newer; none: send a STOP, a no-op that makes the camera publish a fresh
frame) → loop { wait until the frame and the map, frontiers and memory of it have arrived
→ percept → agent → send its action → wait for the answer, which names the frame after the
action } until STOP or the step budget. Rules of the wait:

- **Complete:** detections and pose of the frame, the camera's size, and map, frontiers
  and memory stamped at or after the frame.
- **Late** (``sync_timeout`` passed, the frame is there, some of map / frontiers / memory
  are not): decide on what arrived (counted ``late_frame``).
- **Skipped** (a newer frame has its detections and pose while this one has not): the
  detector skipped it (busy, it takes the newest waiting frame) or it was lost; detections
  and poses arrive in order, so it never will. Decide on the newer frame at once (counted
  ``skipped_frame``): the robot has not moved since the answer.
- **Lost** (``sync_timeout`` passed, the frame's detections or pose never came and nothing
  newer did): a STOP (a no-op) fetches a fresh frame, and if that one is lost too, the goal
  ends in an error.
- **Never older than the last answer:** the stamp the last action's answer reported (or
  the frame decided on last, if newer) is a floor. Detections, poses and images stamped
  before it are refused (counted ``stale_frame``; ones taken while the action ran, between
  the previous floor and this one, are simply not needed and dropped silently), and so is
  a map, frontiers or memory publication older than the one already applied (a
  reordering; those are reliable, in-order topics, so it is one from before a restart).
- **Time went back:** an answer stamped before the floor means the source's time began
  again (a restarted simulator): everything buffered is forgotten ("time went back" is
  logged) and a STOP fetches a fresh frame of the new timeline, instead of waiting for
  frames that will never come.

**Continuous mode** (the agent yields :class:`~oval_ros.navigation.motion.Motion` s): a motion
goes to the base's path follower (:class:`SendMotion`) and runs while the camera keeps
streaming; every ``redecide_period`` (every frame for a motion that asks for it) the runner
decides on the newest frame that is ready (its map, frontiers and memory arrived), with
``Percept.moving`` set. A decision that yields the motion in flight sends nothing; another
motion replaces it (the base preempts without stopping). When the base reports the motion
ended (:meth:`GoalRunner.on_motion_answer`: arrived, or blocked, naming the frame after it
stopped), the decision waits for that frame as after a discrete action. No ready frame for
``step_timeout`` while moving ends the goal in an error.

Service answers (the query and every action) must come within ``step_timeout``; a cancel
ends the goal at the next tick, whatever it waits for. The query is sent again every
``query_retry`` until then: a request to a memory node that was killed and restarted is
lost while DDS still lists the dead server (until its lease runs out), and a query is
idempotent. An action is never sent twice (the base may have moved): one unanswered for
``action_retry`` is withdrawn and a STOP, a no-op, is sent every ``action_retry`` instead;
its answer names the frame where the robot now is, and the goal goes on from there
(whether or not the lost action was carried out). Nothing answered by ``step_timeout``
after the action: the goal ends in an error.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import Enum, auto
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from oval_ros.actions import Action
from oval_ros.detections import Detection
from oval_ros.navigation.agent import AgentRun, OvalAgent
from oval_ros.navigation.motion import Motion
from oval_ros.navigation.percept import Percept
from oval_ros.navigation.verification import describe
from oval_ros.robot import DEFAULT_ROBOT, RobotDescription
from oval_ros.stamp_guard import ahead_of_clock

PARTS = ("map", "frontiers", "memory")
NS = 1_000_000_000


def _s(stamp_ns: int) -> str:
    return f"{stamp_ns / NS:.3f} s"


class Reporter(Protocol):
    """Where the runner's log lines and counted drops go (the node's logger and counter)."""

    def info(self, text: str) -> None:
        """An informational line."""
        ...

    def warn(self, text: str) -> None:
        """A warning."""
        ...

    def drop(self, reason: str, detail: str) -> None:
        """One refused or degraded input, counted by reason."""
        ...


@dataclass(frozen=True)
class CameraPose:
    """The camera in the map frame: position (m), yaw of the optical axis and its tilt
    (rad, positive up)."""

    x: float
    y: float
    yaw: float
    tilt: float

    @staticmethod
    def from_matrix(t: NDArray[np.float64]) -> CameraPose:
        """From the 4x4 map <- optical transform (optical z is the viewing direction)."""
        z = t[:3, 2]
        return CameraPose(float(t[0, 3]), float(t[1, 3]), math.atan2(z[1], z[0]),
                          math.asin(max(-1.0, min(1.0, float(z[2])))))


@dataclass
class _Frame:
    detections: tuple[Detection, ...] | None = None
    pose: CameraPose | None = None
    rgb: NDArray[np.uint8] | None = None


class FrameSync:
    """What arrived about each camera frame, by stamp (ns), and the floor stamp.

    Keeps the ``capacity`` frames that appeared most recently (by arrival, not by stamp: a
    new timeline's small stamps must not be the ones evicted), and always the floor's frame
    while it is awaited.

    Detections and images join the frame (a pose's stamp) nearest to their stamp within
    ``slop_ns`` (0: the same stamp), once no nearer pose can come (one at or after their
    stamp has arrived, or they are not after the frame's).

    Every input may carry the node's clock (``clock_ns``; 0 = not known yet). With
    ``max_future_ns`` set, an input stamped further ahead of it is refused ("future_stamp"),
    and a map / frontiers / memory stamp kept from before the clock fell behind it (the
    clock went back, or the input came before the clock was known) is forgotten, so one
    far-future publication cannot make every later one look stale (stamp poisoning).
    """

    def __init__(self, reporter: Reporter, capacity: int = 32,
                 max_future_ns: int | None = None,
                 robot: RobotDescription = DEFAULT_ROBOT, slop_ns: int = 0) -> None:
        if capacity < 2:  # the awaited frame plus a newer one
            raise ValueError("capacity must be >= 2")
        if slop_ns < 0:
            raise ValueError("slop_ns must be >= 0")
        self.slop_ns = slop_ns
        if max_future_ns is not None and max_future_ns <= 0:
            raise ValueError("max_future_ns must be > 0")
        self.reporter = reporter
        self.robot = robot  # the percept is the base's pose, from the camera's
        self.capacity = capacity
        self.max_future_ns = max_future_ns
        self._frames: OrderedDict[int, _Frame] = OrderedDict()
        self._parts = dict.fromkeys(PARTS, -1)
        self.camera: tuple[int, int] | None = None  # image (width, height)
        # The newest of the last action's answer and the frame decided on last (-1: none
        # yet), and the floor before it.
        self.floor = -1
        self._previous_floor = -1
        self.time_went_back = 0

    # -- inputs ------------------------------------------------------------------------
    def add_detections(self, stamp: int, detections: Sequence[Detection],
                       clock_ns: int = 0) -> bool:
        """The detections of frame ``stamp``; False when refused (older than the floor, or
        ahead of the clock)."""
        frame = self._frame(stamp, "detections", clock_ns, self.slop_ns)
        if frame is not None:
            frame.detections = tuple(detections)
        return frame is not None

    def add_pose(self, stamp: int, pose: CameraPose, clock_ns: int = 0) -> bool:
        """The camera pose of frame ``stamp``; False when refused."""
        frame = self._frame(stamp, "camera pose", clock_ns)
        if frame is not None:
            frame.pose = pose
        return frame is not None

    def add_rgb(self, stamp: int, rgb: NDArray[np.uint8], clock_ns: int = 0) -> bool:
        """The colour image of frame ``stamp`` (only the vision endpoint reads it)."""
        frame = self._frame(stamp, "image", clock_ns, self.slop_ns)
        if frame is not None:
            frame.rgb = rgb
        return frame is not None

    def add_part(self, name: str, stamp: int, clock_ns: int = 0) -> bool:
        """A map / frontiers / memory publication stamped ``stamp``: True when the adapter
        should apply it, False when it is older than the one already applied or ahead of
        the clock (refused)."""
        if self._ahead(stamp, clock_ns, name):
            return False
        if self._ahead(self._parts[name], clock_ns):
            self.reporter.warn(f"the {name} kept is of frame {_s(self._parts[name])}, ahead of "
                               f"the node's clock ({_s(clock_ns)}): forgotten")
            self._parts[name] = -1
        if stamp < self._parts[name]:
            self.reporter.drop("stale_frame", f"{name} of frame {_s(stamp)} after the one of "
                               f"{_s(self._parts[name])}: refused")
            return False
        self._parts[name] = stamp
        return True

    def plausible(self, stamp: int, clock_ns: int, what: str) -> bool:
        """False (refused, counted "future_stamp") for an input stamped too far ahead of
        the clock: for what the adapter must check before taking it in."""
        return not self._ahead(stamp, clock_ns, what)

    def set_camera(self, width: int, height: int) -> None:
        """The camera's image size (from camera_info)."""
        self.camera = (int(width), int(height))

    def decided_on(self, stamp: int) -> None:
        """A decision was made on frame ``stamp``: nothing older is needed any more, and an
        answer older than it means time went back."""
        if stamp > self.floor:
            self._previous_floor, self.floor = self.floor, stamp

    def action_answered(self, stamp: int) -> bool:
        """The last action's answer reported frame ``stamp``: it becomes the floor. True when
        time went back (``stamp`` before the floor, or before the frame decided on last):
        everything buffered is forgotten."""
        if stamp < self.floor:
            self.time_went_back += 1
            self.reporter.warn(f"time went back: an action's answer reports frame {_s(stamp)}, "
                               f"before frame {_s(self.floor)} answered or decided on before; "
                               "resynchronising (buffered frames forgotten) "
                               f"[{self.time_went_back} so far]")
            self._frames.clear()
            self._parts = dict.fromkeys(PARTS, -1)
            self.floor = self._previous_floor = stamp
            return True
        self._previous_floor, self.floor = self.floor, stamp
        for old in [s for s in self._frames if s < stamp - self.slop_ns]:
            del self._frames[old]  # never used again: decisions are on frames >= the floor
        return False

    # -- queries -----------------------------------------------------------------------
    def complete(self, stamp: int) -> bool:
        """Whether detections and pose of frame ``stamp`` have arrived."""
        frame = self._frames.get(stamp)
        return (frame is not None and frame.pose is not None
                and self._joined(stamp, "detections") is not None)

    def behind(self, stamp: int) -> list[str]:
        """Which of map / frontiers / memory have not reached frame ``stamp`` yet."""
        return [name for name in PARTS if self._parts[name] < stamp]

    def ready(self, stamp: int) -> bool:
        """Whether a decision on frame ``stamp`` has everything it waits for."""
        return self.camera is not None and self.complete(stamp) and not self.behind(stamp)

    def next_complete_after(self, stamp: int) -> int | None:
        """The oldest complete frame newer than ``stamp`` (the lost-frame rule)."""
        newer = [s for s in self._frames if s > stamp and self.complete(s)]
        return min(newer) if newer else None

    def first_frame(self) -> int | None:
        """A goal's first frame: the newest complete one or, if newer, the one the memory
        reflects (its detections may still be on the way); None when there is none (a
        stamp of 0 means "no frame yet")."""
        low = max(self.floor, 1)
        stamps = [s for s in self._frames if s >= low and self.complete(s)]
        if self._parts["memory"] >= low:
            stamps.append(self._parts["memory"])
        return max(stamps) if stamps else None

    def newest_ready_after(self, stamp: int) -> int | None:
        """The newest frame after ``stamp`` with everything a decision waits for (the
        continuous mode's re-decisions)."""
        newer = [s for s in self._frames if s > stamp and self.ready(s)]
        return max(newer) if newer else None

    def percept(self, stamp: int, collided: bool, moving: bool = False) -> Percept:
        """The agent's percept of complete frame ``stamp`` (camera size known)."""
        pose = self._frames[stamp].pose
        joined, image = self._joined(stamp, "detections"), self._joined(stamp, "rgb")
        if joined is None or joined.detections is None or pose is None or self.camera is None:
            raise ValueError(f"frame {_s(stamp)} is not complete")
        x, y, yaw = self.robot.base_on_floor(pose.x, pose.y, pose.yaw)
        return Percept(x, y, yaw, pose.tilt, collided, joined.detections,
                       self.camera[0], self.camera[1], None if image is None else image.rgb,
                       moving)

    def _joined(self, stamp: int, part: str) -> _Frame | None:
        """The entry whose ``part`` ("detections" or "rgb") joins frame ``stamp``: the
        nearest within the slop that is no nearer another frame's pose, and decided (its
        own entry when the slop is 0)."""
        poses = [s for s, f in self._frames.items() if f.pose is not None]
        best: int | None = None
        for s, f in self._frames.items():
            if getattr(f, part) is None or abs(s - stamp) > self.slop_ns:
                continue
            if any(abs(s - p) < abs(s - stamp) for p in poses):
                continue  # another frame's
            if s > stamp and max(poses, default=-1) < s:
                continue  # a nearer pose may still come
            if best is None or (abs(s - stamp), s) < (abs(best - stamp), best):
                best = s
        return None if best is None else self._frames[best]

    def _ahead(self, stamp: int, clock_ns: int, what: str = "") -> bool:
        """Whether ``stamp`` is too far ahead of a known clock; refused (counted) when
        ``what`` names the input."""
        if self.max_future_ns is None or not ahead_of_clock(stamp, clock_ns,
                                                              self.max_future_ns):
            return False
        if what:
            self.reporter.drop("future_stamp", f"{what} of frame {_s(stamp)}, more than "
                               f"{_s(self.max_future_ns)} ahead of the node's clock "
                               f"({_s(clock_ns)}): refused")
        return True

    def _frame(self, stamp: int, what: str, clock_ns: int, slop_ns: int = 0) -> _Frame | None:
        """The entry for an input stamped ``stamp`` (None: refused); one that joins a
        frame up to ``slop_ns`` later is not stale up to that much before the floor."""
        if stamp < 0:
            self.reporter.drop("bad_stamp", f"{what} stamped {stamp} ns: refused")
            return None
        if self._ahead(stamp, clock_ns, what):
            return None
        if stamp < self.floor - slop_ns:
            if stamp <= self._previous_floor - slop_ns:
                self.reporter.drop("stale_frame", f"{what} of frame {_s(stamp)}, older than "
                                   f"frame {_s(self.floor)} of the last answer: refused")
            return None  # else taken while the action ran: not needed
        frame = self._frames.get(stamp)
        if frame is None:
            frame = self._frames[stamp] = _Frame()
            if len(self._frames) > self.capacity:
                # The earliest to appear goes, unless it is of the answered frame (awaited).
                oldest = next((s for s in self._frames if abs(s - self.floor) > self.slop_ns),
                              next(iter(self._frames)))
                del self._frames[oldest]
        return frame


@dataclass(frozen=True)
class RunnerConfig:
    """Timeouts of a goal (s): ``sync_timeout`` for the frame after an action,
    ``step_timeout`` for each service answer, ``start_timeout`` for the query service;
    ``query_retry``: the query (idempotent) is sent again when unanswered this long;
    ``action_retry``: an action unanswered this long is followed by a STOP (a no-op) that
    fetches the frame where the robot now is; ``redecide_period``: continuous mode, how often
    the agent re-decides while the base moves."""

    sync_timeout: float = 10.0
    step_timeout: float = 30.0
    start_timeout: float = 5.0
    query_retry: float = 3.0
    action_retry: float = 10.0
    redecide_period: float = 0.5

    def __post_init__(self) -> None:
        if not min(self.sync_timeout, self.step_timeout, self.start_timeout,
                   self.query_retry, self.action_retry, self.redecide_period) > 0.0:
            raise ValueError("timeouts must be > 0 s")


class GoalOutcome(Enum):
    """How a goal ended (the strings travel in NavigationStatus.outcome)."""

    STOPPED = "stopped"
    STEP_BUDGET_EXHAUSTED = "step_budget_exhausted"
    CANCELLED = "cancelled"
    ERROR = "error"


@dataclass(frozen=True)
class QueryAnswer:
    """The memory's answer to the goal query: the goal's one resolution as searched for
    (its terms, resolved goal first; the layers that supplied them; its modifiers, kept as
    preferences; whether any layer knew the goal; the concepts an ambiguous resolution
    could not choose between), which the run and the status use whole."""

    success: bool
    message: str
    terms: tuple[str, ...] = ()
    term_sources: tuple[str, ...] = ()
    modifiers: tuple[str, ...] = ()
    known: bool = False
    competing: tuple[str, ...] = ()


@dataclass(frozen=True)
class StepAnswer:
    """The action executor's answer: whether it executed, collided, and the frame after."""

    success: bool
    message: str
    collided: bool = False
    stamp: int = 0


@dataclass(frozen=True)
class MotionAnswer:
    """The base's result of the motion in flight: ``success`` when it ended (arrived, or
    ``blocked``) with ``stamp`` the first frame after the base stopped; a failure (refused,
    cancelled by someone else, timed out) ends the goal."""

    success: bool
    message: str
    blocked: bool = False
    stamp: int = 0


@dataclass(frozen=True)
class SendQuery:
    """Ask the memory for the goal's terms (its synonym layers)."""

    goal: str
    synonyms: tuple[str, ...]


@dataclass(frozen=True)
class SendAction:
    """Execute a discrete action; ``counted``: a step of the agent (False for the STOPs that
    only fetch a fresh frame)."""

    action: Action
    counted: bool = True


@dataclass(frozen=True)
class SendMotion:
    """Continuous mode: hand the base this motion, replacing the one in flight."""

    motion: Motion


@dataclass(frozen=True)
class Finish:
    """The goal is over."""

    outcome: GoalOutcome
    message: str


Command = SendQuery | SendAction | SendMotion | Finish


class _Phase(Enum):
    WAITING_FOR_QUERY_SERVICE = auto()
    QUERYING = auto()
    ACTING = auto()  # an action was sent; waiting for its answer
    SYNCING = auto()  # waiting for the frame the answer named
    MOVING = auto()  # continuous mode: the base runs a motion (or the camera streams)
    DONE = auto()


class GoalRunner:
    """One goal from acceptance to its end; ``make_run(answer)`` builds the agent's episode
    from the memory's resolution of the goal (:class:`QueryAnswer`)."""

    def __init__(
        self,
        goal_id: str,
        text: str,
        synonyms: Sequence[str],
        frames: FrameSync,
        make_run: Callable[[QueryAnswer], AgentRun],
        config: RunnerConfig,
        reporter: Reporter,
        now: float,
        action_service: str = "the action service",
    ) -> None:
        self.goal_id = goal_id
        self.text = text
        self.synonyms = tuple(synonyms)
        self.frames = frames
        self.config = config
        self._make_run = make_run
        self._reporter = reporter
        self._action_service = action_service
        self.run: AgentRun | None = None
        self.steps = 0
        self.path_length = 0.0
        self.terms: list[str] = []
        self.term_sources: list[str] = []
        self.modifiers: list[str] = []
        self.known = False
        self.competing: list[str] = []
        self.outcome: GoalOutcome | None = None
        self.message = ""
        self._phase = _Phase.WAITING_FOR_QUERY_SERVICE
        self._deadline = now + config.start_timeout
        self._answer: QueryAnswer | StepAnswer | MotionAnswer | None = None
        self._motion: Motion | None = None  # continuous mode: the motion in flight
        # The frame decided on last and the base's map pose in it (x, y, yaw): where a
        # motion's map-frame path is tied to odometry.
        self.decision: tuple[int, tuple[float, float, float]] | None = None
        self._next_decision = 0.0
        self._want: int | None = None  # the frame the next decision waits for
        self._collided = False
        self._started = False
        self._last_xy: tuple[float, float] | None = None
        self._verifications_reported = 0
        self._cancel = False
        self._resync = False  # time went back: fetch a fresh frame before deciding
        self._counted = True  # whether the action in flight is one of the agent's
        self._refetched = False  # a STOP fetched a fresh frame for a lost one
        self._retry_at = math.inf  # when an unanswered query or action is followed up
        self.retries = 0

    @property
    def agent(self) -> OvalAgent | None:
        """The agent, once the goal is resolved."""
        return self.run.agent if self.run is not None else None

    @property
    def done(self) -> bool:
        """Whether the goal is over (``outcome`` is set)."""
        return self._phase is _Phase.DONE

    @property
    def needs_query_service(self) -> bool:
        """Whether the next tick asks if the memory's query service is available."""
        return self._phase is _Phase.WAITING_FOR_QUERY_SERVICE

    @property
    def waiting_for(self) -> int | None:
        """The frame the next decision waits for (None when waiting for something else)."""
        return self._want if self._phase is _Phase.SYNCING else None

    def reconfigure(self, config: RunnerConfig) -> None:
        """New timeouts, used from the next deadline on."""
        self.config = config

    # -- events ------------------------------------------------------------------------
    def cancel(self) -> None:
        """End the goal ("cancelled") at the next tick, whatever it is waiting for."""
        self._cancel = True

    def on_query_answer(self, answer: QueryAnswer) -> None:
        """The memory answered the goal query (ignored unless the runner is querying)."""
        if self._phase is _Phase.QUERYING:
            self._answer = answer

    def on_motion_answer(self, answer: MotionAnswer) -> None:
        """The base ended the motion in flight (ignored unless one is)."""
        if self._phase is _Phase.MOVING and self._motion is not None:
            self._answer = answer

    def on_step_answer(self, answer: StepAnswer) -> None:
        """The executor answered an action; its stamp raises the floor even when the goal
        ended meanwhile (a cancel, a timeout)."""
        went_back = answer.success and self.frames.action_answered(answer.stamp)
        if self._phase is _Phase.ACTING:
            self._answer = answer
            if went_back:  # the answered frame's parts came before it and were refused
                self._answer, self._resync = None, True
                self._collided = answer.collided  # the percept after the action carries it

    def tick(self, now: float, query_ready: bool = True) -> Command | None:
        """What to do next at time ``now`` (s, any steady clock); ``query_ready``: whether
        the memory's query service is available."""
        if self._phase is _Phase.DONE:
            return None
        if self._cancel:
            return self._finish(GoalOutcome.CANCELLED, "cancelled by request")
        if self._phase is _Phase.WAITING_FOR_QUERY_SERVICE:
            if query_ready:
                self._phase, self._deadline = _Phase.QUERYING, now + self.config.step_timeout
                self._retry_at = now + self.config.query_retry
                return SendQuery(self.text, self.synonyms)
            if now > self._deadline:
                return self._finish(GoalOutcome.ERROR, "memory/query is not available")
            return None
        if self._phase in (_Phase.QUERYING, _Phase.ACTING):
            return self._on_answer(now)
        if self._phase is _Phase.MOVING:
            return self._while_moving(now)
        return self._maybe_decide(now)

    # -- steps of the life -------------------------------------------------------------
    def _on_answer(self, now: float) -> Command | None:
        if self._resync:
            self._resync = False
            return self._send(Action.STOP, now, counted=False)
        answer, self._answer = self._answer, None
        if answer is None:
            if now > self._deadline:
                what = ("memory/query" if self._phase is _Phase.QUERYING
                        else self._action_service)
                return self._finish(GoalOutcome.ERROR, f"no answer from {what} in time")
            if now >= self._retry_at:
                return self._retry(now)
            return None
        if isinstance(answer, QueryAnswer):
            return self._on_terms(answer, now)
        assert isinstance(answer, StepAnswer)  # a motion's is taken only while moving
        if not answer.success:
            return self._finish(GoalOutcome.ERROR, f"{self._action_service} refused: "
                                f"{answer.message}")
        if self._counted:  # a STOP that only fetched a frame keeps the collision flag
            self._collided = answer.collided
        self._sync_on(answer.stamp, now)
        return self._maybe_decide(now)

    def _retry(self, now: float) -> Command:
        """The query again, or a STOP after an unanswered action (the deadline stays)."""
        self.retries += 1
        if self._phase is _Phase.QUERYING:
            self._retry_at = now + self.config.query_retry
            self._reporter.warn(f"goal {self.goal_id}: no answer from memory/query in "
                                f"{self.config.query_retry:g} s; asking again "
                                f"[{self.retries}]")
            return SendQuery(self.text, self.synonyms)
        self._retry_at = now + self.config.action_retry
        self._reporter.warn(f"goal {self.goal_id}: no answer from {self._action_service} in "
                            f"{self.config.action_retry:g} s; sending a STOP (no-op) to learn "
                            f"where the robot is [{self.retries}]")
        self._counted = False  # the lost action's collision flag is unknown
        self._collided = False
        return SendAction(Action.STOP, counted=False)

    def _on_terms(self, answer: QueryAnswer, now: float) -> Command | None:
        if not answer.success:
            return self._finish(GoalOutcome.ERROR, f"memory refused the goal: {answer.message}")
        if not answer.terms or not answer.terms[0]:
            return self._finish(GoalOutcome.ERROR, "memory answered no terms for the goal")
        self._reporter.info(f"goal {self.goal_id}: {answer.message}")
        self.terms, self.term_sources = list(answer.terms), list(answer.term_sources)
        self.modifiers, self.known = list(answer.modifiers), answer.known
        self.competing = list(answer.competing)
        if not self.known:
            self._reporter.warn(f"goal {self.goal_id} {self.text!r} is unknown to every "
                                "synonym layer: searching for it as typed")
        self.run = self._make_run(answer)
        self._reporter.info(f"goal {self.goal_id}: {self.text!r}, synonyms "
                            f"{list(answer.terms[1:])}, modifiers {self.modifiers}")
        first = self.frames.first_frame()
        if first is None:  # no frame at all: a STOP (a no-op) makes the camera send one
            return self._send(Action.STOP, now, counted=False)
        self._collided = False
        self._sync_on(first, now)
        return self._maybe_decide(now)

    def _sync_on(self, stamp: int, now: float) -> None:
        self._phase, self._want = _Phase.SYNCING, stamp
        self._deadline = now + self.config.sync_timeout

    def _maybe_decide(self, now: float) -> Command | None:
        stamp = self._want
        assert stamp is not None and self.run is not None
        frames = self.frames
        newer = None if frames.complete(stamp) else frames.next_complete_after(stamp)
        if newer is not None:
            # Detections and poses arrive in order: a newer frame complete first means this
            # one was skipped (a detector busy with an older frame takes the newest waiting
            # one). The robot has not moved since the answer, so the newer frame is as good.
            self._reporter.drop("skipped_frame", f"frame {_s(stamp)} has no detections and "
                                f"{_s(newer)} has; deciding on {_s(newer)}")
            self._sync_on(newer, now)
            stamp = newer
        if not frames.ready(stamp):
            if now < self._deadline:
                return None
            if frames.camera is None:
                return self._finish(GoalOutcome.ERROR, "no valid camera/camera_info received")
            if not frames.complete(stamp):  # and nothing newer is (see above)
                if not self._refetched:
                    # A camera drops frames and a restarted node loses some: ask for a
                    # fresh one (a STOP is a no-op) before giving up.
                    self._refetched = True
                    self._reporter.drop("lost_frame", f"frame {_s(stamp)} lost and none "
                                        "newer; fetching a fresh one with a STOP")
                    return self._send(Action.STOP, now, counted=False)
                return self._finish(GoalOutcome.ERROR, f"frame {_s(stamp)} never arrived; "
                                    "are the camera, the detector, mapping and memory "
                                    "running?")
            behind = frames.behind(stamp)
            if behind:
                self._reporter.drop("late_frame", f"{'/'.join(behind)} behind frame "
                                    f"{_s(stamp)}; deciding on what arrived")
        return self._decide(stamp, now, moving=False)

    def _while_moving(self, now: float) -> Command | None:
        """Continuous mode: the motion's end, or a re-decision on the newest ready frame."""
        answer, self._answer = self._answer, None
        if isinstance(answer, MotionAnswer):
            self._motion = None
            if not answer.success:
                return self._finish(GoalOutcome.ERROR, f"the base's path follower: "
                                    f"{answer.message}")
            if self.frames.action_answered(answer.stamp):
                self._collided = False  # time went back: decide on the new timeline's frames
                self._deadline = now + self.config.step_timeout
                return None
            self._collided = answer.blocked
            self._sync_on(answer.stamp, now)
            return self._maybe_decide(now)
        if now < self._next_decision:
            return None
        stamp = self.frames.newest_ready_after(self.frames.floor)
        if stamp is None:
            if now > self._deadline:
                return self._finish(GoalOutcome.ERROR, f"no complete frame in "
                                    f"{self.config.step_timeout:g} s while the base moved; are "
                                    "the camera, the detector, mapping and memory running?")
            return None
        self._collided = False
        return self._decide(stamp, now, moving=self._motion is not None)

    def _decide(self, stamp: int, now: float, moving: bool) -> Command | None:
        """The agent's decision on frame ``stamp`` and what it asks for."""
        assert self.run is not None
        frames = self.frames
        percept = frames.percept(stamp, self._collided, moving)
        frames.decided_on(stamp)
        self.decision = (stamp, (percept.x, percept.y, percept.yaw))
        self._refetched = False
        if self._last_xy is not None:
            self.path_length += math.hypot(percept.x - self._last_xy[0],
                                           percept.y - self._last_xy[1])
        self._last_xy = percept.xy
        action = self.run.step(percept) if self._started else self.run.start(percept)
        self._started = True
        self._report_verifications()
        if action is None or action is Action.STOP:
            outcome = self.run.outcome
            if outcome is not None and outcome.stopped:
                return self._finish(GoalOutcome.STOPPED, f"STOP ({outcome.reason.value})")
            return self._finish(GoalOutcome.STEP_BUDGET_EXHAUSTED,
                                "no STOP within the step budget")
        if isinstance(action, Motion):
            return self._move(action, now)
        return self._send(action, now)

    def _move(self, motion: Motion, now: float) -> SendMotion | None:
        """Keep the motion in flight when the agent asks for it again, else send it."""
        assert self.agent is not None
        self.steps = self.agent.steps
        self._phase, self._want = _Phase.MOVING, None
        self._deadline = now + self.config.step_timeout
        self._next_decision = now + (0.0 if motion.every_frame else self.config.redecide_period)
        if motion == self._motion:
            return None
        self._motion = motion
        return SendMotion(motion)

    def _send(self, action: Action, now: float, counted: bool = True) -> SendAction:
        self._counted = counted
        if counted:
            self.steps += 1
        self._phase, self._want = _Phase.ACTING, None
        self._deadline = now + self.config.step_timeout
        self._retry_at = now + self.config.action_retry
        return SendAction(action, counted)

    def _report_verifications(self) -> None:
        """Log every verification the agent finished since the last decision."""
        agent = self.agent
        assert agent is not None
        for result in agent.verifications[self._verifications_reported:]:
            self._reporter.info(f"goal {self.goal_id}: {describe(result)}")
        self._verifications_reported = len(agent.verifications)

    def _finish(self, outcome: GoalOutcome, message: str) -> Finish:
        self._phase, self.outcome, self.message = _Phase.DONE, outcome, message
        return Finish(outcome, message)
