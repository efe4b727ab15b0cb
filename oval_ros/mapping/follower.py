"""Turns a planned path into the paper's discrete actions, replanning when needed."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from oval_ros.actions import FORWARD_STEP_M, Action
from oval_ros.geometry import wrap_angle
from oval_ros.mapping.obstacle_map import ObstacleMap
from oval_ros.mapping.planner import (
    PlannedPath,
    PlannerConfig,
    cell_costs,
    plan_path,
    segment_clear,
)


class FollowStatus(Enum):
    """Where the follower stands after its last call."""

    IDLE = "idle"
    FOLLOWING = "following"
    ARRIVED = "arrived"
    UNREACHABLE = "unreachable"


@dataclass(frozen=True)
class FollowerConfig:
    """Turn when the heading error exceeds half a 30° turn, else step forward."""

    turn_threshold: float = math.radians(15.0)
    waypoint_tolerance: float = 0.15
    goal_tolerance: float = FORWARD_STEP_M
    # A blocked forward move marks an obstacle this far ahead of the robot centre.
    blocked_mark_distance: float = 0.25
    planner: PlannerConfig = field(default_factory=PlannerConfig)


class PathFollower:
    """Follows a path to a goal point (or to within ``goal_radius`` of it)."""

    def __init__(self, config: FollowerConfig | None = None) -> None:
        self.config = config or FollowerConfig()
        self.status = FollowStatus.IDLE
        self.path: PlannedPath | None = None
        self.replans = 0
        self._index = 1
        self._goal: tuple[float, float, float | None] | None = None
        self._map_version = -1
        self._force_replan = False

    def reset(self) -> None:
        """Drop the current path and goal."""
        self.__init__(self.config)  # type: ignore[misc]

    def notify_blocked(self, pose: tuple[float, float, float], grid: ObstacleMap) -> None:
        """A forward move failed: remember an obstacle just ahead and replan next call."""
        x, y, yaw = pose
        d = self.config.blocked_mark_distance
        grid.mark_obstacle(np.array([[x + d * math.cos(yaw), y + d * math.sin(yaw)]]))
        self._force_replan = True

    def _replan(
        self, xy: tuple[float, float], grid: ObstacleMap, goal: tuple[float, float],
        goal_radius: float | None,
    ) -> bool:
        self.path = plan_path(grid, xy, goal, self.config.planner, goal_radius)
        self._index = 1
        self._force_replan = False
        self._map_version = grid.version
        self.replans += 1
        return self.path is not None

    def _path_still_clear(self, xy: tuple[float, float], grid: ObstacleMap) -> bool:
        assert self.path is not None
        rest = self.path.points[self._index :]
        if rest.shape[0] == 0:
            return True
        row, col = grid.world_to_index(np.asarray(xy))
        cost = cell_costs(grid, self.config.planner)
        h, w = cost.shape
        on_free = 0 <= row < h and 0 <= col < w and np.isfinite(cost[row, col])
        # From the robot itself only when it stands on passable ground (it may sit in
        # the inflation margin after a blocked move).
        pts = np.vstack([np.asarray(xy)[None, :], rest]) if on_free else rest
        return segment_clear(grid, pts, self.config.planner)

    def update(
        self,
        pose: tuple[float, float, float],
        grid: ObstacleMap,
        goal: tuple[float, float],
        goal_radius: float | None = None,
    ) -> FollowStatus:
        """Arrived, unreachable, or following ``path`` (planned again when the goal changed,
        a move was blocked, or a new map blocks the rest of it) from waypoint ``index``."""
        x, y, _ = pose
        xy = (float(x), float(y))
        key = (float(goal[0]), float(goal[1]), goal_radius)
        if self._goal != key:
            self._goal = key
            self.path = None
        d_goal = math.hypot(goal[0] - x, goal[1] - y)
        if d_goal <= (goal_radius if goal_radius is not None else self.config.goal_tolerance):
            self.status = FollowStatus.ARRIVED
            return self.status
        need = self.path is None or self._force_replan
        if not need and grid.version != self._map_version:
            self._map_version = grid.version
            need = not self._path_still_clear(xy, grid)
        if need and not self._replan(xy, grid, goal, goal_radius):
            self.status = FollowStatus.UNREACHABLE
            return self.status
        assert self.path is not None
        pts = self.path.points
        last = pts.shape[0] - 1
        while self._index < last and math.hypot(
            pts[self._index, 0] - x, pts[self._index, 1] - y
        ) <= self.config.waypoint_tolerance:
            self._index += 1
        tx, ty = pts[min(self._index, last)]
        arrived = self._index >= last and math.hypot(tx - x, ty - y) <= self.config.goal_tolerance
        self.status = FollowStatus.ARRIVED if arrived else FollowStatus.FOLLOWING
        return self.status

    @property
    def index(self) -> int:
        """The waypoint of ``path`` being steered to."""
        return self._index

    def next_action(
        self,
        pose: tuple[float, float, float],
        grid: ObstacleMap,
        goal: tuple[float, float],
        goal_radius: float | None = None,
    ) -> Action | None:
        """The next action toward the goal; None when arrived or unreachable (see status)."""
        if self.update(pose, grid, goal, goal_radius) is not FollowStatus.FOLLOWING:
            return None
        assert self.path is not None
        x, y, yaw = pose
        pts = self.path.points
        tx, ty = pts[min(self._index, pts.shape[0] - 1)]
        err = wrap_angle(math.atan2(ty - y, tx - x) - yaw)
        if abs(err) > self.config.turn_threshold:
            return Action.TURN_LEFT if err > 0 else Action.TURN_RIGHT
        return Action.MOVE_FORWARD
