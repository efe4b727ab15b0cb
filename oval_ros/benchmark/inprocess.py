"""The whole OVAL core against the simulator in one process (benchmark harness).

Per step: the agent's action → simulator step → observation → labeller detections →
depth into the obstacle map → detections into memory → :class:`Percept` back to the agent
(frontiers are extracted on demand by :class:`InProcessWorldView`, which gives the same
list as extracting them every frame). The harness is also the evaluator: success and SPL
come from :mod:`sim_bridge.ground_truth`, which the agent never sees. Deterministic for a
seed: the labeller's and the agent's generators are seeded from it, rendering is
bit-identical, and the memory is an in-memory store.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from oval_ros.actions import Action
from oval_ros.goals.embedding import shared_matcher
from oval_ros.goals.resolution import GoalResolver
from oval_ros.goals.synonyms import SynonymProvider
from oval_ros.mapping.frontiers import FrontierConfig
from oval_ros.mapping.obstacle_map import ObstacleMap, ObstacleMapConfig
from oval_ros.mapping.scoring import CooccurrenceTable
from oval_ros.memory.query import query_terms
from oval_ros.memory.store import MemoryConfig, MemoryStore
from oval_ros.navigation.agent import (
    AgentConfig,
    AgentRun,
    OvalAgent,
    episode_seed,
    unsure_goal,
)
from oval_ros.navigation.lifelong import LifelongConfig, LifelongState
from oval_ros.navigation.percept import EpisodeOutcome, Percept
from oval_ros.navigation.verification import VerificationResult
from oval_ros.navigation.vision_endpoint import VisionEndpoint
from oval_ros.navigation.world_view import InProcessWorldView
from sim_bridge.ground_truth import is_success, shortest_path_length, spl
from sim_bridge.labeller import AutoLabeller, InstanceInfo, LabellerConfig, load_vocabulary
from sim_bridge.session import SimSession
from sim_bridge.simulator import Observation, SimConfig
from sim_bridge.world import World


@dataclass(frozen=True)
class SystemConfig:
    """Everything the in-process system is built from (each part's own config)."""

    sim: SimConfig = field(default_factory=SimConfig)
    labeller: LabellerConfig = field(default_factory=LabellerConfig)
    map: ObstacleMapConfig = field(default_factory=ObstacleMapConfig)
    frontiers: FrontierConfig = field(default_factory=FrontierConfig)
    memory: MemoryConfig = field(default_factory=MemoryConfig)
    agent: AgentConfig = field(default_factory=AgentConfig)
    lifelong: LifelongConfig = field(default_factory=LifelongConfig)
    # Keep RGB frames in the percepts (only the vision endpoint reads them).
    percept_rgb: bool = False
    # Sim time per action (s): frame stamps, hence the labeller's per-frame noise streams,
    # are those the sim_bridge node publishes, so a ROS run sees the same detections.
    step_duration: float = 0.25


@dataclass(frozen=True)
class EpisodeResult:
    """One goal's episode as the evaluator sees it.

    ``path_length`` is the simulator's travelled length p; ``shortest`` the geodesic l
    from the start (inf when unreachable, then ``spl`` is 0); ``trajectory`` the robot's
    (x, y) after every step, the start first.
    """

    goal: str
    group: str
    outcome: EpisodeOutcome
    steps: int
    path_length: float
    trajectory: list[tuple[float, float]]
    actions: list[Action]
    success: bool
    shortest: float
    spl: float
    verifications: list[VerificationResult]


class InProcessSystem:
    """Simulator + auto-labeller + obstacle map + memory + agent for one world.

    ``seed`` seeds the labeller and, with the goal's index, each episode's agent.
    """

    def __init__(self, world: World, config: SystemConfig | None = None, seed: int = 0,
                 endpoint: VisionEndpoint | None = None) -> None:
        self.world = world
        self.config = cfg = config or SystemConfig()
        self.seed = seed
        self.session = SimSession(cfg.sim, cfg.step_duration, world)
        assert self.session.sim is not None
        self.sim = self.session.sim
        self.labeller = AutoLabeller(load_vocabulary(), cfg.labeller, seed)
        self.instances = {o.instance_id: InstanceInfo(o.category, o.color_name)
                          for o in world.objects}
        self.omap = ObstacleMap(cfg.map)
        self.memory = MemoryStore(cfg.memory)
        self.view = InProcessWorldView(self.omap, self.memory, cfg.frontiers)
        self.lifelong = LifelongState(cfg.lifelong, [self.omap.clear, self.memory.clear_scene])
        self.use_synonyms(SynonymProvider())
        self.table = CooccurrenceTable.load()
        self.endpoint = endpoint
        self.episodes = 0

    def use_synonyms(self, provider: SynonymProvider) -> None:
        """Resolve goals with ``provider`` (and the embedding over its lexicon's groups)."""
        self.synonyms = provider
        self.resolver = GoalResolver(provider, shared_matcher(tuple(provider.lexicon.groups)))

    def close(self) -> None:
        """Release the simulator and the memory."""
        self.sim.close()
        self.memory.close()

    def __enter__(self) -> InProcessSystem:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def run_episode(
        self,
        goal: str,
        group: str,
        start: tuple[float, float, float] | None = None,
        floor: int = 0,
        typed: str | None = None,
    ) -> EpisodeResult:
        """Search for ``goal`` (typed text, resolved once by :class:`GoalResolver`; the
        evaluator judges success against it as a category name; ``typed``, when given, is
        what the robot is told instead). A new
        ``group`` (or reset_between_goals) starts from scratch; ``start`` (x, y, yaw) is
        required then, otherwise the robot goes on from where the last goal ended."""
        fresh = self.lifelong.begin_goal(group)
        if start is None:
            if fresh and self.episodes == 0:
                raise ValueError("the first goal needs a start pose")
            self.session.restart_here()
            pose = self.sim.pose
            start = (pose.x, pose.y, pose.yaw)
            floor = pose.floor
        else:
            self.session.start_in(self.world, start, floor)
        agent = OvalAgent(self.config.agent, self.view, self.lifelong,
                          seed=episode_seed(self.seed, self.episodes), table=self.table,
                          endpoint=self.endpoint)
        self.episodes += 1
        # The memory node's query makes the same search (GoalResolver.search, then the
        # store's term normalisation), so both harnesses search for the same terms.
        search = self.resolver.search(typed or goal, (), self.memory.labels())
        terms = query_terms(search.terms[0], search.terms[1:], self.memory.preprocessor)[0] \
            if search.terms else ()
        if not terms:
            raise ValueError(f"goal {goal!r}: {search.describe()}")
        run = AgentRun(agent, terms[0], terms[1:], search.modifiers,
                       unsure_goal(search.known, search.competing))
        trajectory = [(start[0], start[1])]
        actions: list[Action] = []
        action = run.start(self._sense(collided=False))
        while action is not None:
            if not isinstance(action, Action):
                raise ValueError("the in-process harness executes discrete actions only; "
                                 "the continuous mode needs a base with a path follower")
            actions.append(action)
            if action is Action.STOP:
                break
            collided = self.session.step(action).collided
            pose = self.sim.pose
            trajectory.append((pose.x, pose.y))
            action = run.step(self._sense(collided))
        assert run.outcome is not None
        pose = self.sim.pose
        stopped = run.outcome.stopped
        success = stopped and is_success(self.world, goal, pose.floor, pose.x, pose.y)
        shortest = shortest_path_length(self.world, floor, start[:2], goal)
        score = spl(success, shortest, self.sim.path_length) if math.isfinite(shortest) else 0.0
        return EpisodeResult(goal, group, run.outcome, run.outcome.steps, self.sim.path_length,
                             trajectory, actions, success, shortest, score,
                             list(agent.verifications))

    def run_group(self, goals: Sequence[str], group: str, start: tuple[float, float, float],
                  floor: int = 0) -> list[EpisodeResult]:
        """Goals one after another in one group, each starting where the last ended."""
        results = [self.run_episode(goals[0], group, start, floor)]
        results += [self.run_episode(g, group) for g in goals[1:]]
        return results

    def _sense(self, collided: bool) -> Percept:
        """Observe, label, update map and memory; the agent's percept of it."""
        obs = self.session.observe()
        stamp_ns = self.session.stamp_ns
        detections = self.labeller.label(obs.seg, obs.depth, self.instances, frame_key=stamp_ns)
        self._integrate(obs)
        self.memory.insert_detections(obs.rgb, obs.depth, obs.intrinsics, obs.T_map_optical,
                                      detections, stamp_ns * 1e-9)
        return Percept(
            obs.pose.x, obs.pose.y, obs.pose.yaw, obs.pose.tilt, collided, tuple(detections),
            obs.intrinsics.width, obs.intrinsics.height,
            obs.rgb if self.config.percept_rgb else None,
        )

    def _integrate(self, obs: Observation) -> None:
        # floor_z as the mapping node derives it from the camera pose (bit-identical).
        floor_z = float(obs.T_map_optical[2, 3]) - self.config.sim.camera_height
        self.omap.integrate(obs.depth, obs.intrinsics, obs.T_map_optical, floor_z)
