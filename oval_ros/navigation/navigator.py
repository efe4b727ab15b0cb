"""The navigation node's state without ROS: what arrives, and the goals it starts.

:class:`Navigator` keeps the frame synchronisation (:class:`FrameSync`), the memory feed and
the mirror world view the agent plans in, the lifelong state shared by the goals of a group,
and starts goals: :meth:`Navigator.accept` applies the acceptance rule
(:mod:`oval_ros.navigation.acceptance`) and makes the goal's :class:`GoalRunner`, whose k-th
agent episode is seeded ``episode_seed(seed, k)``. The node converts messages into the
``take_*`` calls and serialises them (one lock); nothing here blocks or talks to ROS.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from oval_ros.goals.labels import LabelPreprocessor
from oval_ros.goals.synonyms import LexiconLayer
from oval_ros.mapping.frontiers import Frontier
from oval_ros.mapping.obstacle_map import ObstacleMapConfig, OccupancyExport
from oval_ros.mapping.scoring import CooccurrenceTable
from oval_ros.memory.entry import EvidenceConfig
from oval_ros.memory.feed import MemoryFeed, MemoryUpdate
from oval_ros.memory.query import QueryConfig
from oval_ros.navigation.acceptance import ACCEPTED, RunningGoal, acceptance
from oval_ros.navigation.agent import (
    AgentConfig,
    AgentRun,
    OvalAgent,
    episode_seed,
    unsure_goal,
)
from oval_ros.navigation.goal_runner import (
    FrameSync,
    GoalRunner,
    QueryAnswer,
    Reporter,
    RunnerConfig,
)
from oval_ros.navigation.lifelong import LifelongConfig, LifelongState
from oval_ros.navigation.searched import SearchedConfig
from oval_ros.navigation.world_view import MirrorWorldView
from oval_ros.robot import RobotDescription


@dataclass(frozen=True)
class CallbackReporter:
    """A :class:`Reporter` from three callables (a node's logger and drop counter)."""

    info: Callable[[str], None]
    warn: Callable[[str], None]
    drop: Callable[[str, str], None]


@dataclass(frozen=True)
class NavigatorSetup:
    """What is fixed at start (the node's read-only parameters)."""

    robot: RobotDescription
    map_config: ObstacleMapConfig
    query_config: QueryConfig  # the mirror answers the agent's queries as the memory node
    evidence: EvidenceConfig
    seed: int
    action_service: str  # named in the runner's messages
    max_future_ns: int
    slop_ns: int
    searched: SearchedConfig = field(default_factory=SearchedConfig)


class Navigator:
    """Inputs into the frames and the mirror; new goals into runners (not thread-safe)."""

    def __init__(self, setup: NavigatorSetup, reporter: Reporter,
                 request_rejection: Callable[[int, Sequence[str]], None],
                 labels: LabelPreprocessor, runner_config: RunnerConfig,
                 agent_config: AgentConfig) -> None:
        self.setup = setup
        self.reporter = reporter
        self.frames = FrameSync(reporter, max_future_ns=setup.max_future_ns, robot=setup.robot,
                                slop_ns=setup.slop_ns)
        self.feed = MemoryFeed()
        self.view = MirrorWorldView(setup.map_config, request_rejection, setup.query_config,
                                    setup.evidence)
        self.lifelong = LifelongState(LifelongConfig(searched=setup.searched))
        self.table = CooccurrenceTable.load()
        self.lexicon = LexiconLayer()
        # Replaced by the runtime parameters (the runner's timeouts by the node, which also
        # hands them to the running goal).
        self.labels = labels
        self.runner_config = runner_config
        self.agent_config = agent_config
        self.goals_started = 0

    # -- goals -------------------------------------------------------------------------
    def accept(self, text: str, synonyms: Sequence[str], group: str,
               running: RunningGoal | None, now: float) -> GoalRunner | str:
        """The new goal's runner (its group begun), or why it is refused."""
        reason = acceptance(self.labels, text, synonyms, self.lexicon.knows, running)
        if reason != ACCEPTED:
            return reason
        runner = GoalRunner(uuid.uuid4().hex[:12], text.strip(), list(synonyms), self.frames,
                            self._new_run, self.runner_config, self.reporter, now,
                            self.setup.action_service)
        self.lifelong.begin_goal(group or (self.lifelong.group or ""))
        return runner

    def _new_run(self, answer: QueryAnswer) -> AgentRun:
        """The agent's episode for the memory's resolution of the goal (the k-th goal:
        episode_seed(seed, k))."""
        agent = OvalAgent(self.agent_config, self.view, self.lifelong,
                          seed=episode_seed(self.setup.seed, self.goals_started),
                          table=self.table)
        self.goals_started += 1
        return AgentRun(agent, answer.terms[0], answer.terms[1:], answer.modifiers,
                        unsure_goal(answer.known, answer.competing))

    # -- inputs ------------------------------------------------------------------------
    def take_map(self, stamp: int, occ: OccupancyExport, clock_ns: int) -> None:
        """The mapping node's map, unless the sync refuses its stamp."""
        res = self.setup.map_config.resolution
        if abs(occ.resolution - res) < 1e-6:  # float32 on the wire
            occ = OccupancyExport(occ.data, occ.origin, res)
        if self.frames.add_part("map", stamp, clock_ns):
            self.view.set_map(occ)

    def take_frontiers(self, stamp: int, frontiers: list[Frontier], clock_ns: int) -> None:
        """The mapping node's frontiers, unless the sync refuses their stamp."""
        if self.frames.add_part("frontiers", stamp, clock_ns):
            self.view.set_frontiers(frontiers)

    def take_memory(self, update: MemoryUpdate, clock_ns: int) -> bool:
        """A snapshot or a change of the memory: into the feed, which orders them; the
        mirror follows what the feed applied. Returns whether anything was applied."""
        if not self.frames.plausible(update.stamp, clock_ns, "memory"):
            return False
        applied = self.feed.offer(update)
        if not applied:
            return False
        if any(u.full for u in applied):
            self.view.set_entries(list(self.feed.entries.values()))
        else:
            for u in applied:
                self.view.update_entries(u.entries, u.removed)
        self.frames.add_part("memory", self.feed.stamp, clock_ns)
        return True
