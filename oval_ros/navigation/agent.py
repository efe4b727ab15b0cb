"""OVAL's navigation loop (paper Algorithm 1) as a step-driven generator (no ROS).

Protocol: ``OvalAgent.run(goal, synonyms, first_percept)`` is a generator that yields one
:class:`~oval_ros.actions.Action` at a time and must be sent the :class:`Percept` observed
after executing it; its return value (``StopIteration.value``) is the
:class:`EpisodeOutcome`. A STOP is the last action: the value sent after it is ignored.
:class:`AgentRun` wraps this as ``start(percept) -> Action | None`` and
``step(percept) -> Action | None`` (None: the episode is over, ``outcome`` is set), which is
all a harness — the in-process benchmark or a ROS node's callbacks — has to drive.

Every branch of the loop is a named generator used with ``yield from``; every action goes
through ``_act``, which counts steps and ends the episode (by an internal exception) when
the step budget is spent.

Continuous mode (``AgentConfig.continuous``): the same decisions, but every motion is a
:class:`~oval_ros.navigation.motion.Motion` (a planned path, a turn in place) that a path
follower on the base executes while percepts keep coming (``Percept.moving``); the agent
re-decides at each of them (a new candidate interrupts a trip, a map that blocks the path
replans it) and yields the motion to keep or the one that replaces it. Look-arounds and
verification's K views are one continuous turn (the views are the frames nearest each 30°
mark); the camera is never tilted (the base's follower cannot). The budget is charged by
:func:`~oval_ros.navigation.motion.motion_cost`; STOP stays an :class:`Action`.
"""

from __future__ import annotations

import functools
import math
from collections import deque
from collections.abc import Generator, Sequence
from dataclasses import dataclass, field, replace
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from oval_ros.actions import FORWARD_STEP_M, TURN_ANGLE_RAD, Action
from oval_ros.geometry import wrap_angle
from oval_ros.mapping.follower import FollowerConfig, FollowStatus, PathFollower
from oval_ros.mapping.frontiers import Frontier, frontier_positions
from oval_ros.mapping.obstacle_map import ObstacleMap
from oval_ros.mapping.planner import DistanceField, PlannerConfig, distance_field, goal_region
from oval_ros.mapping.scoring import (
    CooccurrenceTable,
    ScoringConfig,
    choose_frontier,
    nearest_frontier,
)
from oval_ros.navigation.lifelong import LifelongState
from oval_ros.navigation.motion import Motion, motion_cost
from oval_ros.navigation.percept import (
    Candidate,
    EndReason,
    EpisodeOutcome,
    Percept,
    Target,
    TargetKind,
)
from oval_ros.navigation.searched import (
    ObjectSizes,
    ViewpointConfig,
    choose_viewpoint,
    recognition_range,
)
from oval_ros.navigation.verification import (
    VerificationConfig,
    VerificationResult,
    View,
    goal_terms,
    verify,
)
from oval_ros.navigation.vision_endpoint import VisionEndpoint
from oval_ros.navigation.world_view import WorldView

Steps = Generator[Action | Motion, Percept, None]


class FrontierPolicy(Enum):
    """OVAL's probability score (Eq. 2-3), or the nearest frontier by path (baseline)."""

    SCORE = "score"
    NEAREST = "nearest"


class GoResult(Enum):
    """How a trip to a target ended."""

    ARRIVED = "arrived"
    UNREACHABLE = "unreachable"
    STEP_CAP = "step_cap"
    INTERRUPTED = "interrupted"  # a new goal candidate appeared in memory on the way


@dataclass(frozen=True)
class AgentConfig:
    """Tunables of the loop.

    ``goal_radius``: a candidate is reached within this distance of its memory position X;
    0.7 m keeps a STOP inside the 1.0 m success radius with 0.3 m for the error of X.
    ``target_step_cap``: steps allowed for one trip before the target is given up.
    ``interrupt_on_new_candidate``: leave a frontier trip when memory gains a new goal
    candidate (Algorithm 1 queries memory again at once instead of after the trip).
    ``failed_spot_radius``: candidates this close to a spot that failed verification in
    this episode are skipped (a repeated wrong label there would loop forever).
    ``search_unsearched``: with no frontier and no candidate left, look around from
    viewpoints over the explored space the camera has not seen closely enough to recognise
    the goal in (:mod:`oval_ros.navigation.searched`) before walking at random.
    ``reapproach_attempts``: how often a candidate whose verification was inconclusive (in
    none of the views, or weak goal evidence over it) is verified again from another side
    (a stand-off at least ``reapproach_angle`` round the candidate from the robot) before it
    is rejected; 0 by default: it never fired in the 100 episodes of the development seed
    (the runs with and without it were identical).
    ``continuous``: yield :class:`Motion` s for a path follower instead of discrete actions
    (see the module docstring); ``turn_speed``: their look-arounds and verification turns go
    at most this fast (rad/s; 0: the base's limit), so that the camera and the detector see
    every 30° of them (the discrete mode stops for a frame at each).
    """

    max_steps: int = 500
    look_around_turns: int = 12
    goal_radius: float = 0.7
    target_step_cap: int = 150
    face_tolerance: float = math.radians(15.0)
    frontier_policy: FrontierPolicy = FrontierPolicy.NEAREST
    scoring: ScoringConfig = field(default_factory=ScoringConfig)
    follower: FollowerConfig = field(default_factory=FollowerConfig)
    use_verification: bool = False
    verification: VerificationConfig = field(default_factory=VerificationConfig)
    interrupt_on_new_candidate: bool = True
    failed_spot_radius: float = 0.5
    random_walk_forward: int = 8
    search_unsearched: bool = True
    viewpoints: ViewpointConfig = field(default_factory=ViewpointConfig)
    reapproach_attempts: int = 0
    reapproach_angle: float = math.radians(135.0)
    continuous: bool = False
    turn_speed: float = 1.0


# The tilted look at an entry the 12 views missed, after the view facing it: a view
# 30° to each side, back to facing (6 steps with LOOK_DOWN and LOOK_UP).
_TILTED_SWEEP: tuple[tuple[Action, bool], ...] = (
    (Action.TURN_LEFT, True), (Action.TURN_RIGHT, False), (Action.TURN_RIGHT, True),
    (Action.TURN_LEFT, False),
)


def _view_of(p: Percept) -> View:
    """A percept as verification's view: its detections, image size and pose."""
    return View(p.detections, p.image_width, p.image_height, (p.x, p.y, p.yaw))


# Continuous mode: a blocked motion marks obstacles this far to each side of the heading too.
_BUMP_SPREAD = math.radians(45.0)


class _BudgetSpentError(Exception):
    """The step budget ran out (unwinds the generator stack to ``run``)."""


class OvalAgent:
    """Algorithm 1 over a :class:`WorldView`; ``seed`` feeds every random choice."""

    def __init__(
        self,
        config: AgentConfig,
        view: WorldView,
        lifelong: LifelongState,
        seed: int,
        table: CooccurrenceTable | None = None,
        endpoint: VisionEndpoint | None = None,
    ) -> None:
        self.config = config
        self.view = view
        self.lifelong = lifelong
        self.rng = np.random.default_rng(seed)
        self.table = table or CooccurrenceTable.load()
        self.sizes = _object_sizes(self.lifelong.searched.config.default_size)
        self.endpoint = endpoint
        if config.verification.use_vision_endpoint and endpoint is None:
            self.endpoint = VisionEndpoint(config.verification.endpoint)
        self.verifications: list[VerificationResult] = []
        self._percept: Percept | None = None
        self._target: Target | None = None
        self._candidates_tried = 0
        self._frontiers_tried = 0
        # Which branch of Algorithm 1 the episode is in, and the path being followed
        # (for status reports and markers only).
        self.phase = "idle"
        self._follower: PathFollower | None = None
        self._plan_cache: tuple[ObstacleMap, tuple[int, int], ObstacleMap] | None = None

    # --- Algorithm 1 ----------------------------------------------------------------------
    def run(self, goal: str, synonyms: Sequence[str], percept: Percept,
            preferences: Sequence[str] = (), verify: bool = False
            ) -> Generator[Action | Motion, Percept, EpisodeOutcome]:
        """The episode for one goal (see the module docstring for the protocol);
        ``preferences``: the goal's modifiers, which rank candidates before C; ``verify``:
        verify before STOP even where ``use_verification`` is off (:func:`unsure_goal`)."""
        self._preferences = tuple(preferences)
        self._verifying = self.config.use_verification or verify
        self._begin(goal, synonyms, percept)
        try:
            yield from self._level_camera()
            yield from self._look_around()
            while True:
                chosen = self._select_candidate()
                if chosen is not None:
                    if (yield from self._pursue(*chosen)):
                        self._spend_step()
                        yield Action.STOP
                        return self._outcome(True)
                    continue
                frontier = self._choose_frontier()
                if frontier is not None:
                    yield from self._explore(frontier)
                    continue
                spot = self._choose_viewpoint() if self.config.search_unsearched else None
                if spot is not None:
                    yield from self._search_from(spot)
                else:
                    yield from self._random_walk()
        except _BudgetSpentError:
            return self._outcome(False)

    @property
    def steps(self) -> int:
        """Steps of the budget spent so far (continuous mode: step-equivalents, rounded up)."""
        return self._steps

    def progress(self) -> tuple[str, Target | None, int, int]:
        """(phase, current target, candidates tried, frontier trips) of the running episode."""
        return self.phase, self._target, self._candidates_tried, self._frontiers_tried

    def current_path(self) -> list[tuple[float, float]]:
        """Waypoints (x, y) of the path being followed (empty when none)."""
        path = self._follower.path if self._follower is not None else None
        return [] if path is None else [(float(x), float(y)) for x, y in path.points]

    def _level_camera(self) -> Steps:
        """Tilt the camera back up where a tilted look was cut short by the last goal's
        budget (only where verification may tilt it: a fixed camera's pitch is left alone)."""
        if not self.config.verification.look_down or self.config.continuous:
            return
        for _ in range(3):
            tilt = self._now.tilt
            if tilt > -1e-6:
                return
            yield from self._act(Action.LOOK_UP)
            if self._now.tilt <= tilt:
                return

    def _look_around(self) -> Steps:
        """Turn 360° in place (12 × 30°), letting mapping and memory see all around."""
        self.phase = "looking_around"
        if self.config.continuous:
            yield from self._spin(self.config.look_around_turns * TURN_ANGLE_RAD)
            return
        for _ in range(self.config.look_around_turns):
            yield from self._act(Action.TURN_LEFT)

    def _pursue(self, candidate: Candidate,
                radius: float) -> Generator[Action | Motion, Percept, bool]:
        """Go to within ``radius`` of a candidate, face it, verify; True = STOP here. A
        candidate that cannot be reached is marked tried; at one that fails verification the
        memory is also told "this entry is not a <goal>" (its goal evidence is discounted;
        the object stays remembered for other goals). An inconclusive failure (the entry in
        none of the views, or weak goal evidence over it) is looked at again from another
        stand-off first, ``reapproach_attempts`` times."""
        target = Target(TargetKind.CANDIDATE, candidate.xy, candidate.id, candidate.label)
        self._target = target
        self.phase = "going_to_candidate"
        result = yield from self._go_to(candidate.xy, radius, watch=None)
        if result is not GoResult.ARRIVED:
            self._mark_tried(candidate)
            return False
        for attempt in range(1 + self.config.reapproach_attempts):
            if attempt:
                spot = self._other_standoff(candidate)
                if spot is None:
                    break
                self.phase = "going_to_candidate"
                if (yield from self._go_to(spot, None, watch=None)) is not GoResult.ARRIVED:
                    break
            yield from self._face(candidate.xy)
            if not self._verifying:
                self._reason = EndReason.ARRIVED
                return True
            check = yield from self._verify(candidate)
            self._target = replace(target, score=check.score)
            if check.passed:
                self._reason = EndReason.VERIFIED
                return True
            if check.seen and check.phi == 0.0:  # seen, and no goal box over it: not it
                break
        self.view.reject_entry(candidate.id, self._terms)
        self._failed_spots.append(candidate.xy)
        self._mark_tried(candidate)
        return False

    def _other_standoff(self, candidate: Candidate) -> tuple[float, float] | None:
        """A navigable, reachable point ``goal_radius`` minus the follower's tolerance from
        the candidate, at least ``reapproach_angle`` round it from where the robot stands,
        the shortest path first (None: no such point)."""
        omap = self._planning_map()
        f = distance_field(omap, self._now.xy, self._choice_planner)
        if f is None:
            return None
        r = max(self.config.goal_radius - self.config.follower.goal_tolerance, omap.resolution)
        here = math.atan2(self._now.y - candidate.xy[1], self._now.x - candidate.xy[0])
        angles = here + np.linspace(0.0, 2.0 * math.pi, 12, endpoint=False)
        spots = np.stack([candidate.xy[0] + r * np.cos(angles),
                          candidate.xy[1] + r * np.sin(angles)], axis=1)
        round_it = np.abs(np.angle(np.exp(1j * (angles - here))))
        far = round_it >= self.config.reapproach_angle - 1e-9
        rows, cols = omap.world_to_index(spots)
        h, w = omap.obstacle.shape
        inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
        nav = np.zeros(len(spots), dtype=bool)
        nav[inside] = omap.navigable()[rows[inside], cols[inside]]
        length = f.at(spots)
        ok = far & nav & np.isfinite(length)
        if not ok.any():
            return None
        i = int(np.argmin(np.where(ok, length, np.inf)))
        return (float(spots[i, 0]), float(spots[i, 1]))

    def _explore(self, frontier: Frontier) -> Steps:
        """Go to a frontier, mark it tried, look around there. A trip cut short by a new
        goal candidate leaves the frontier untried (the loop turns to the candidate)."""
        self._target = Target(TargetKind.FRONTIER, frontier.position)
        self.phase = "exploring"
        self._frontiers_tried += 1
        watch = (
            {c.id for c in self._untried_candidates()}
            if self.config.interrupt_on_new_candidate else None
        )
        result = yield from self._go_to(frontier.position, None, watch)
        if result is GoResult.INTERRUPTED:
            return
        self.lifelong.tried_frontiers.add(frontier.position)
        if result is GoResult.ARRIVED:
            yield from self._look_around()

    def _search_from(self, spot: tuple[float, float]) -> Steps:
        """Go to a viewpoint over unsearched space and look around there; a trip cut short
        by a new goal candidate ends at once (the loop turns to the candidate)."""
        self._target = Target(TargetKind.VIEWPOINT, spot)
        self.phase = "searching"
        self._viewpoints.append(spot)
        watch = {c.id for c in self._untried_candidates()}
        result = yield from self._go_to(spot, None, watch)
        if result is GoResult.ARRIVED:
            yield from self._look_around()

    def _random_walk(self) -> Steps:
        """No candidate, no frontier: turn a random number of times, then walk straight
        until blocked or ``random_walk_forward`` steps."""
        self.phase = "random_walk"
        turns = int(self.rng.integers(0, 12))
        if self.config.continuous:
            yield from self._spin(turns * TURN_ANGLE_RAD)
            p, reach = self._now, self.config.random_walk_forward * FORWARD_STEP_M
            ahead = (p.x + reach * math.cos(p.yaw), p.y + reach * math.sin(p.yaw))
            yield from self._drive(Motion((p.xy, ahead)))
            return
        for _ in range(turns):
            yield from self._act(Action.TURN_LEFT)
        for _ in range(self.config.random_walk_forward):
            yield from self._act(Action.MOVE_FORWARD)
            if self._now.collided:
                break

    # --- choices --------------------------------------------------------------------------
    def _untried_candidates(self) -> list[Candidate]:
        """Memory hits for the goal minus tried ids and spots that failed verification."""
        r2 = self.config.failed_spot_radius ** 2
        return [
            c for c in self.view.candidates(self._terms, self._preferences)
            if (c.id, self._terms[0]) not in self.lifelong.tried_candidates
            and all((c.xy[0] - f[0]) ** 2 + (c.xy[1] - f[1]) ** 2 > r2
                    for f in self._failed_spots)
        ]

    @property
    def _choice_planner(self) -> PlannerConfig:
        """Targets are chosen by path length on the map as it is; the soft clearance shapes
        only the paths driven to them (both modes choose the same targets)."""
        return replace(self.config.follower.planner, clearance=0.0)

    def _select_candidate(self) -> tuple[Candidate, float] | None:
        """The untried candidate whose evidence most names the goal (in the memory query's
        share steps), then one whose label holds a goal modifier, then with the highest
        confidence, then the shortest path to its goal
        region, and the region radius to plan for; unreachable candidates wait (exploration
        may open a way to them).

        The follower also arrives at the end of its path within ``goal_tolerance``, so the
        plan aims at ``goal_radius − goal_tolerance`` to end within ``goal_radius``; when
        that inner region cannot be reached (an object deep on furniture) it aims at
        ``goal_radius`` itself."""
        candidates = self._untried_candidates()
        if not candidates:
            return None
        omap = self._planning_map()
        f = distance_field(omap, self._now.xy, self._choice_planner)
        if f is None:
            return None
        best: tuple[float, bool, float, float, int] | None = None
        chosen = None
        for c in candidates:
            radius, d = self._approach(omap, f, c)
            key = (-c.share, not c.preferred, -c.confidence, d, c.id)
            if math.isfinite(d) and (best is None or key < best):
                best, chosen = key, (c, radius)
        return chosen

    def _approach(self, omap: ObstacleMap, f: DistanceField, c: Candidate
                  ) -> tuple[float, float]:
        """The goal region's radius round a candidate's X and the path length to it (inf:
        unreachable): ``goal_radius − goal_tolerance``, else ``goal_radius``, else, for an
        object of known size, the nearest reachable cell within ``goal_radius`` plus half
        its extent. X is the middle of what the camera saw of the object, and a large one
        (a sofa behind its coffee table, a bed against two walls) can have no free cell
        within ``goal_radius`` of its middle while its side is in reach."""
        outer = self.config.goal_radius
        inner = max(outer - self.config.follower.goal_tolerance, omap.resolution)
        for radius in (inner, outer):
            region = goal_region(omap, c.xy, radius)
            d = float(f.dist[region].min()) if region.any() else math.inf
            if math.isfinite(d):
                return radius, d
        if c.extent <= 0.0:
            return outer, math.inf
        reachable = goal_region(omap, c.xy, outer + 0.5 * c.extent) & np.isfinite(f.dist)
        if not reachable.any():
            return outer, math.inf
        rows, cols = np.nonzero(reachable)
        xy = omap.index_to_world(rows, cols)
        to_x = np.hypot(xy[:, 0] - c.xy[0], xy[:, 1] - c.xy[1])
        radius = float(to_x.min()) + omap.resolution
        return radius, float(f.dist[rows, cols][to_x <= radius].min())

    def _choose_frontier(self) -> Frontier | None:
        """An untried frontier by OVAL's score (or the nearest by path, per config)."""
        frontiers = self.lifelong.tried_frontiers.filter(self.view.frontiers(self._now.xy))
        if not frontiers:
            return None
        if self.config.frontier_policy is FrontierPolicy.NEAREST:
            f = distance_field(self._planning_map(), self._now.xy, self._choice_planner)
            lengths = None if f is None else f.at(frontier_positions(frontiers))
            return nearest_frontier(frontiers, self._now.xy, lengths)
        return choose_frontier(
            frontiers, self._now.xy, np.array(self._trajectory), self.view.remembered_objects(),
            self._goal, self.table, self.config.scoring, self.rng,
        )

    def _choose_viewpoint(self) -> tuple[float, float] | None:
        """Where to look for the goal in explored space not yet searched for an object of
        its size (None: nowhere left worth a trip)."""
        omap = self._planning_map()
        p = self._now
        reach = recognition_range(self.sizes.of(self._goal), p.image_width, p.image_height,
                                  self.lifelong.searched.config)
        unsearched = self.lifelong.searched.unsearched(omap, reach)
        if not unsearched.any():
            return None
        f = distance_field(omap, p.xy, self._choice_planner)
        if f is None:
            return None
        spot = choose_viewpoint(omap, unsearched, reach, f.dist,
                                self.view.remembered_objects(), self._goal, self.table,
                                self.config.scoring, self._viewpoints, self.config.viewpoints)
        return None if spot is None else spot.xy

    # --- motion ---------------------------------------------------------------------------
    def _go_to(self, goal_xy: tuple[float, float], radius: float | None,
               watch: set[int] | None) -> Generator[Action | Motion, Percept, GoResult]:
        """Follow a planned path to a point (or to within ``radius`` of it), replanning when
        the path is blocked on the current map or a forward move bumped into something."""
        follower = PathFollower(self.config.follower)
        self._follower = follower
        if self.config.continuous:
            return (yield from self._go_along(follower, goal_xy, radius, watch))
        for _ in range(self.config.target_step_cap):
            if watch is not None and any(c.id not in watch for c in self._untried_candidates()):
                return GoResult.INTERRUPTED
            p = self._now
            action = follower.next_action((p.x, p.y, p.yaw), self._planning_map(), goal_xy,
                                          radius)
            if action is None:
                arrived = follower.status is FollowStatus.ARRIVED
                return GoResult.ARRIVED if arrived else GoResult.UNREACHABLE
            yield from self._act(action)
            if action is Action.MOVE_FORWARD and self._now.collided:
                self._bump(p.x, p.y, p.yaw)
                follower.reset()
        return GoResult.STEP_CAP

    def _go_along(self, follower: PathFollower, goal_xy: tuple[float, float],
                  radius: float | None,
                  watch: set[int] | None) -> Generator[Action | Motion, Percept, GoResult]:
        """Continuous ``_go_to``: the planned path goes to the base whole and is yielded
        again at every percept until arrival, a replan (a new map blocks it, the base was
        blocked) replacing it; a trip the base ended short of the goal twice in a row on
        the same path is given up as unreachable."""
        start_steps, ended_short = self._spent, 0
        while self._spent - start_steps < self.config.target_step_cap:
            if watch is not None and any(c.id not in watch for c in self._untried_candidates()):
                return GoResult.INTERRUPTED
            p = self._now
            status = follower.update((p.x, p.y, p.yaw), self._planning_map(), goal_xy, radius)
            if status is not FollowStatus.FOLLOWING:
                return (GoResult.ARRIVED if status is FollowStatus.ARRIVED
                        else GoResult.UNREACHABLE)
            assert follower.path is not None
            motion = Motion(tuple((float(x), float(y)) for x, y in follower.path.points))
            yield from self._move(motion)
            if self._now.moving:
                ended_short = 0
                continue
            if self._now.collided:
                # Blocked or stalled on an arc: what stopped the base may be beside the
                # heading (a door jamb it rubbed), so the mark spans the front of the base.
                for side in (-_BUMP_SPREAD, 0.0, _BUMP_SPREAD):
                    self._bump(self._now.x, self._now.y, self._now.yaw + side)
                follower.reset()
                continue
            ended_short += 1
            if ended_short >= 2:
                return GoResult.UNREACHABLE
            follower.reset()
        return GoResult.STEP_CAP

    def _face(self, target_xy: tuple[float, float]) -> Steps:
        """Turn until the heading is within ``face_tolerance`` of the target."""
        for _ in range(6):
            p = self._now
            err = wrap_angle(math.atan2(target_xy[1] - p.y, target_xy[0] - p.x) - p.yaw)
            if abs(err) <= self.config.face_tolerance:
                return
            if self.config.continuous:
                yield from self._spin(err)
                continue
            yield from self._act(Action.TURN_LEFT if err > 0 else Action.TURN_RIGHT)

    def _verify(self, candidate: Candidate
                ) -> Generator[Action | Motion, Percept, VerificationResult]:
        """Turn 360° collecting K views, then S = ω·φ + (1 − ω)·C_i with the entry's
        confidence as it stands after those views (they refresh the memory too). When the
        test failed at an entry that gained no observation in them, look again with the
        camera tilted down (where enabled and the camera tilts) and judge all views
        together."""
        cfg = self.config.verification
        self.phase = "verifying"
        views: list[View] = []
        images: list[NDArray[np.uint8]] = []
        before = self._entry_now(candidate)
        approach = list(self._recent)  # the frames on the way here, before the turn
        if self.config.continuous:
            yield from self._turning_views(cfg.views, views, images)
        else:
            for _ in range(cfg.views):
                yield from self._act(Action.TURN_LEFT)
                self._keep_view(views, images)
        result = self._judge(candidate, before, views, images, approach)
        if not (result.passed or result.seen) and cfg.look_down and not self.config.continuous:
            tilt = self._now.tilt
            yield from self._act(Action.LOOK_DOWN)
            if self._now.tilt < tilt:  # a camera that cannot tilt leaves it where it was
                self._keep_view(views, images)  # facing the entry
                for turn, keep in _TILTED_SWEEP:
                    yield from self._act(turn)
                    if keep:
                        self._keep_view(views, images)
                yield from self._act(Action.LOOK_UP)
                result = self._judge(candidate, before, views, images, approach)
        self.verifications.append(result)
        return result

    def _turning_views(self, k: int, views: list[View],
                       images: list[NDArray[np.uint8]]) -> Steps:
        """One continuous turn of ``k`` × 30° taking every frame; the views are the frames
        nearest each 30° mark (a mark no frame came near is left out)."""
        nearest: dict[int, tuple[float, Percept]] = {}
        turned, yaw = 0.0, self._now.yaw
        motion = Motion(spin=k * TURN_ANGLE_RAD, every_frame=True,
                        spin_speed=self.config.turn_speed)
        while True:
            yield from self._move(motion)
            p = self._now
            turned += wrap_angle(p.yaw - yaw)
            yaw = p.yaw
            mark = round(turned / TURN_ANGLE_RAD)
            off = abs(turned - mark * TURN_ANGLE_RAD)
            if 1 <= mark <= k and off <= TURN_ANGLE_RAD / 2 and off < nearest.get(
                    mark, (math.inf, p))[0]:
                nearest[mark] = (off, p)
            if not p.moving:
                break
        for mark in sorted(nearest):
            self._keep_view(views, images, nearest[mark][1])

    def _keep_view(self, views: list[View], images: list[NDArray[np.uint8]],
                   percept: Percept | None = None) -> None:
        p = percept or self._now
        views.append(_view_of(p))
        if p.rgb is not None:
            images.append(p.rgb)

    def _entry_now(self, candidate: Candidate) -> Candidate | None:
        """The candidate's entry as the memory holds it now (None: no longer a candidate)."""
        now = self.view.candidates(self._terms, self._preferences)
        return next((c for c in now if c.id == candidate.id), None)

    def _judge(self, candidate: Candidate, before: Candidate | None, views: Sequence[View],
               images: Sequence[NDArray[np.uint8]], approach: Sequence[View]
               ) -> VerificationResult:
        """Eq. 6 over ``views`` (and the ``approach`` frames' boxes over the candidate) with
        the entry's C_i now; seen unless the entry is still a candidate with no more
        observations than ``before``."""
        now = self._entry_now(candidate)
        confidence = (now or candidate).confidence
        seen = now is None or before is None or now.observations > before.observations
        return verify(views, self._goal, self._synonyms, confidence, self.config.verification,
                      self.endpoint, images, seen, candidate.xy, approach)

    def _planning_map(self) -> ObstacleMap:
        """The view's map, plus the cells where forward moves bumped into something (marked
        on a copy made through the occupancy round trip, never on the view's own map)."""
        omap = self.view.obstacle_map()
        if not self._bumps:
            return omap
        cache = self._plan_cache
        if cache is not None and cache[0] is omap and cache[1] == (omap.version, len(self._bumps)):
            return cache[2]
        copy = ObstacleMap.from_occupancy(omap.to_occupancy(), omap.config)
        copy.mark_obstacle(np.array(self._bumps))
        copy.version = omap.version  # the follower's change detection follows the source
        self._plan_cache = (omap, (omap.version, len(self._bumps)), copy)
        return copy

    def _bump(self, x: float, y: float, yaw: float) -> None:
        d = self.config.follower.blocked_mark_distance
        self._bumps.append((x + d * math.cos(yaw), y + d * math.sin(yaw)))

    # --- bookkeeping ----------------------------------------------------------------------
    @property
    def _now(self) -> Percept:
        assert self._percept is not None
        return self._percept

    def _begin(self, goal: str, synonyms: Sequence[str], percept: Percept) -> None:
        self._goal = goal
        self._synonyms = list(synonyms)
        self._terms = goal_terms(goal, synonyms)
        self._steps = 0
        self._spent = 0.0
        self._candidates_tried = 0
        self._frontiers_tried = 0
        self._target = None
        self._reason = EndReason.STEP_BUDGET
        self._failed_spots: list[tuple[float, float]] = []
        self._viewpoints: list[tuple[float, float]] = []
        self._bumps: list[tuple[float, float]] = []
        self._plan_cache = None
        self._trajectory: list[tuple[float, float]] = []
        self.verifications = []
        self._recent: deque[View] = deque(maxlen=self.config.verification.approach_frames)
        self._observe(percept)
        self._in_memory_at_start = {
            c.id for c in self.view.candidates(self._terms, self._preferences)}

    def _spend_step(self) -> None:
        if max(self._steps, self._spent) >= self.config.max_steps:
            raise _BudgetSpentError
        self._steps = max(self._steps, math.ceil(self._spent)) + 1

    def _act(self, action: Action) -> Steps:
        """Emit one action and take in the percept that follows it."""
        self._spend_step()
        self._spent = float(self._steps)
        percept = yield action
        self._observe(percept)

    def _move(self, motion: Motion) -> Steps:
        """Continuous mode: emit a motion (again: the base keeps it going), take in the next
        percept and charge what the base did meanwhile."""
        if self._spent >= self.config.max_steps:
            raise _BudgetSpentError
        p = self._now
        percept = yield motion
        self._observe(percept)
        self._spent += motion_cost((p.x, p.y, p.yaw), (percept.x, percept.y, percept.yaw))
        if percept.collided and not percept.moving:
            self._spent += 1.0  # as a forward move the base refused in the discrete mode
        self._steps = math.ceil(self._spent)

    def _spin(self, angle: float) -> Steps:
        """Continuous mode: turn ``angle`` in place, re-deciding nothing until it ends."""
        yield from self._drive(Motion(spin=angle, spin_speed=self.config.turn_speed))

    def _drive(self, motion: Motion) -> Steps:
        """Continuous mode: one motion until the base has finished it."""
        yield from self._move(motion)
        while self._now.moving:
            yield from self._move(motion)

    def _observe(self, percept: Percept) -> None:
        """Keep the percept; the footprint P_τ gains the position when it changed (a turn in
        place adds nothing, so o_f counts places, not time spent there)."""
        self._percept = percept
        if self._recent.maxlen:
            self._recent.append(_view_of(percept))
        self.lifelong.searched.observe(percept.x, percept.y, percept.yaw,
                                       self.view.obstacle_map())
        if not self._trajectory or self._trajectory[-1] != percept.xy:
            self._trajectory.append(percept.xy)

    def _mark_tried(self, candidate: Candidate) -> None:
        self.lifelong.tried_candidates.add((candidate.id, self._terms[0]))
        self._candidates_tried += 1

    def _outcome(self, stopped: bool) -> EpisodeOutcome:
        target = self._target
        used = (stopped and target is not None and target.entry_id in self._in_memory_at_start)
        return EpisodeOutcome(
            stopped=stopped,
            reason=self._reason if stopped else EndReason.STEP_BUDGET,
            steps=self._steps,
            candidates_tried=self._candidates_tried,
            frontiers_tried=self._frontiers_tried,
            memory_used=used,
            final_target=target,
        )


@functools.cache
def _object_sizes(default: float) -> ObjectSizes:
    """The shipped size table (read once per process: an agent is made per goal)."""
    return ObjectSizes.load(default)


def unsure_goal(known: bool, competing: Sequence[str]) -> bool:
    """Whether a goal's resolution leaves it unsure what to stop at (unknown to every
    synonym layer, or ambiguous between concepts): such a goal is verified before STOP even
    with verification off, since a wrong resolution would otherwise end at the wrong object."""
    return not known or len(competing) > 1


def episode_seed(seed: int, goal_index: int) -> int:
    """The agent's seed for the ``goal_index``-th goal of a run seeded by ``seed``."""
    return seed * 100_003 + goal_index


class AgentRun:
    """One goal's episode as ``start(percept)`` then ``step(percept)`` calls."""

    def __init__(self, agent: OvalAgent, goal: str, synonyms: Sequence[str],
                 preferences: Sequence[str] = (), verify: bool = False) -> None:
        self.agent = agent
        self.goal = goal
        self.synonyms = list(synonyms)
        self.preferences = tuple(preferences)
        self.verify = verify
        self.outcome: EpisodeOutcome | None = None
        self._gen: Generator[Action | Motion, Percept, EpisodeOutcome] | None = None
        self._last: Percept | None = None

    @property
    def done(self) -> bool:
        """Whether the episode is over (``outcome`` is set)."""
        return self.outcome is not None

    def start(self, percept: Percept) -> Action | Motion | None:
        """The first action (or motion, in continuous mode) for the percept at the start
        pose (None: over at once)."""
        if self._gen is not None:
            raise RuntimeError("AgentRun.start() called twice")
        self._gen = self.agent.run(self.goal, self.synonyms, percept, self.preferences,
                                   self.verify)
        self._last = percept
        return self._advance(None)

    def step(self, percept: Percept) -> Action | Motion | None:
        """The next action given the percept after the previous one (None: over)."""
        if self._gen is None or self.outcome is not None:
            raise RuntimeError("step() needs a started, unfinished run")
        self._last = percept
        return self._advance(percept)

    def _advance(self, percept: Percept | None) -> Action | Motion | None:
        assert self._gen is not None and self._last is not None
        try:
            action = next(self._gen) if percept is None else self._gen.send(percept)
        except StopIteration as stop:
            self.outcome = stop.value
            return None
        if action is Action.STOP:
            # STOP ends the episode: finish the generator now so that outcome is ready.
            try:
                self._gen.send(self._last)
            except StopIteration as stop:
                self.outcome = stop.value
        return action
