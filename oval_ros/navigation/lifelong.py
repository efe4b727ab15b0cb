"""State that carries over between goals (the paper's lifelong protocol, §IV-A).

Inside one episode group (same scene, same floor) the map, the memory, the searched area,
the tried frontiers and the tried candidate ids persist, and the robot starts where the
previous goal ended; a new group starts from scratch. ``reset_between_goals`` resets before every
goal, the memory-less "VLFM-like" baseline. Map and memory are owned elsewhere (the
harness, or the mapping and memory nodes), so they are reset through the callables given.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from oval_ros.mapping.frontiers import TriedFrontiers, TriedFrontiersConfig
from oval_ros.navigation.searched import SearchedArea, SearchedConfig


@dataclass(frozen=True)
class LifelongConfig:
    """``reset_between_goals``: forget everything before each goal (baseline);
    ``searched``: the searched-area layer, kept with the map."""

    reset_between_goals: bool = False
    tried_frontiers: TriedFrontiersConfig = field(default_factory=TriedFrontiersConfig)
    searched: SearchedConfig = field(default_factory=SearchedConfig)


class LifelongState:
    """Tried frontiers and candidates, and where the robot looked closely enough to
    recognise objects (:class:`SearchedArea`), of the current group; the group's resets."""

    def __init__(self, config: LifelongConfig | None = None,
                 resetters: Sequence[Callable[[], object]] = ()) -> None:
        self.config = config or LifelongConfig()
        self.tried_frontiers = TriedFrontiers(self.config.tried_frontiers)
        self.searched = SearchedArea(self.config.searched)
        # (entry id, goal): one entry is one object, tried for one goal, not for others.
        self.tried_candidates: set[tuple[int, str]] = set()
        self.group: str | None = None
        self.goals_in_group = 0
        self._resetters = list(resetters)

    def begin_goal(self, group: str) -> bool:
        """Start a goal of ``group``; returns whether everything was reset for it (a new
        group, or ``reset_between_goals``)."""
        fresh = group != self.group or self.config.reset_between_goals
        if fresh:
            self.reset()
            self.group = group
        self.goals_in_group += 1
        return fresh

    def reset(self) -> None:
        """Forget the map, the memory, the searched area and the tried sets."""
        for reset in self._resetters:
            reset()
        self.tried_frontiers.clear()
        self.searched.clear()
        self.tried_candidates.clear()
        self.goals_in_group = 0
