"""Mapping and frontier exploration core (no ROS): obstacle grid from depth, frontiers,
OVAL frontier scoring, grid planner, discrete-action path follower, map files."""

from oval_ros.mapping.follower import FollowerConfig, FollowStatus, PathFollower
from oval_ros.mapping.frontiers import (
    Frontier,
    FrontierConfig,
    TriedFrontiers,
    TriedFrontiersConfig,
    extract_frontiers,
)
from oval_ros.mapping.map_io import load_map, save_map
from oval_ros.mapping.obstacle_map import ObstacleMap, ObstacleMapConfig, OccupancyExport
from oval_ros.mapping.planner import (
    PlannedPath,
    PlannerConfig,
    UnknownMode,
    distance_field,
    nearest_reachable_cell,
    plan_path,
)
from oval_ros.mapping.scoring import (
    Choice,
    CooccurrenceTable,
    ScoringConfig,
    choose_frontier,
    nearest_frontier,
    score_frontiers,
)

__all__ = [
    "Choice",
    "CooccurrenceTable",
    "FollowStatus",
    "FollowerConfig",
    "Frontier",
    "FrontierConfig",
    "ObstacleMap",
    "ObstacleMapConfig",
    "OccupancyExport",
    "PathFollower",
    "PlannedPath",
    "PlannerConfig",
    "ScoringConfig",
    "TriedFrontiers",
    "TriedFrontiersConfig",
    "UnknownMode",
    "choose_frontier",
    "distance_field",
    "extract_frontiers",
    "load_map",
    "nearest_frontier",
    "nearest_reachable_cell",
    "plan_path",
    "save_map",
    "score_frontiers",
]
