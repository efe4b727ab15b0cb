"""The navigation node's runtime parameters as plain data, and what they configure.

:data:`TUNABLE` lists each (name, default, description, low, high) in declaration order; the
ranges are the descriptors' (rclpy enforces them), the rest is validated by building the
configurations from them (:func:`runner_config`, :func:`agent_config`). The goal runner's
(:data:`RUNNER`) apply at once, to the running goal too; the others (:data:`AGENT`)
configure the agent, built per goal (:data:`NEXT_GOAL`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple

from oval_ros.mapping.follower import FollowerConfig
from oval_ros.mapping.planner import PlannerConfig
from oval_ros.mapping.scoring import Choice, ScoringConfig
from oval_ros.navigation.agent import AgentConfig, FrontierPolicy
from oval_ros.navigation.goal_runner import RunnerConfig
from oval_ros.navigation.verification import VerificationConfig
from oval_ros.navigation.vision_endpoint import VisionEndpointConfig
from oval_ros.robot import DEFAULT_ROBOT, RobotDescription


class Tunable(NamedTuple):
    """One runtime parameter: its name, default, description and range (None: no range)."""

    name: str
    default: Any
    description: str
    low: float | None
    high: float | None


TUNABLE: tuple[Tunable, ...] = tuple(Tunable(*row) for row in (
    ("sync_timeout", 10.0, "wait at most this long for the map, frontiers and memory of a "
     "frame (s)", 0.1, 600.0),
    ("step_timeout", 30.0, "answer timeout of the action service and memory/query (s)",
     0.1, 600.0),
    ("query_retry", 3.0, "memory/query is sent again when unanswered this long (s)",
     0.1, 600.0),
    ("action_retry", 10.0, "an action unanswered this long is followed by a STOP (no-op) "
     "that fetches the current frame; actions are never resent (s)", 0.1, 600.0),
    ("redecide_period", 0.5, "continuous mode: the agent decides again this often while the "
     "base moves (s)", 0.05, 60.0),
    ("a_d", 1.0, "A_d, weight of the distance term o_d", 0.0, 100.0),
    ("a_s", 0.5, "A_s, weight of the semantic term o_s", 0.0, 100.0),
    ("a_f", 1.0, "A_f, weight of the footprint term o_f", 0.0, 100.0),
    ("sigma_d", 1.0, "sigma of o_d's kernel (m)", 0.01, 100.0),
    ("sigma_s", 1.0, "sigma of o_s's kernel (m)", 0.01, 100.0),
    ("sigma_f", 1.0, "sigma of o_f's kernel (m)", 0.01, 100.0),
    ("d_th", 5.0, "o_d is 0 beyond this distance (m)", 0.0, 1000.0),
    ("use_distance", True, "use o_d", None, None),
    ("use_semantic", True, "use o_s", None, None),
    ("use_footprint", True, "use o_f", None, None),
    ("frontier_choice", "argmax", "argmax or softmax", None, None),
    ("softmax_temperature", 0.1, "softmax temperature", 1e-3, 100.0),
    ("max_steps", 500, "step budget per goal", 1, 100000),
    ("look_around_turns", 12, "30-degree turns of a look-around", 0, 36),
    ("goal_radius", 0.7, "a candidate is reached within this distance (m; a large "
                     "object out of reach there: plus half its size)", 0.05, 5.0),
    ("target_step_cap", 150, "steps before a target is given up", 1, 100000),
    ("frontier_policy", "nearest", "nearest (the default: the score did not pay) or score "
     "(OVAL's probability score)", None, None),
    ("use_verification", False, "verify before STOP (off by default: it did not pay)", None,
     None),
    ("omega", 0.5, "S = omega*phi + (1-omega)*C", 0.0, 1.0),
    ("verify_threshold", 0.4, "STOP iff S >= this", 0.0, 1.0),
    ("verify_min_phi", 0.0, "STOP also needs phi >= this (0 = the paper's rule: S alone)",
     0.0, 1.0),
    ("verify_look_down", True, "an entry in none of the 12 views is looked at again with "
     "the camera tilted down (LOOK_DOWN / LOOK_UP; false for a camera that cannot tilt)",
     None, None),
    ("verify_at_candidate", False, "phi counts only goal boxes over the candidate's column "
     "(false: anywhere in the 360-degree views)", None, None),
    ("verify_approach_frames", 0, "phi also counts the goal boxes over the candidate in this "
     "many frames before the verification turn (0 = the turn's views alone)", 0, 10000),
    ("verify_approach_range", 3.0, "of those frames, only the ones taken within this "
     "distance of the candidate count (m)", 0.0, 50.0),
    ("reapproach_attempts", 0, "an inconclusive verification (the entry in none of the "
     "views, or weak evidence over it) is repeated from another side this often", 0, 5),
    ("path_clearance", 0.1, "continuous mode: paths keep this much beyond the robot's "
     "radius from obstacles where there is room (a cost, not a wall: narrow doors stay "
     "passable), so the path follower's corner cutting clears door frames (m)", 0.0, 2.0),
    ("turn_speed", 1.0, "continuous mode: look-arounds and verification turns go at most "
     "this fast (rad/s; 0 = the base's limit), so the camera and detector see every 30 "
     "degrees", 0.0, 10.0),
    ("search_unsearched", True, "with no frontier and no candidate left, look around from "
     "viewpoints over explored space not yet seen closely enough for the goal's size, "
     "before walking at random", None, None),
))
RUNNER = frozenset({"sync_timeout", "step_timeout", "query_retry", "action_retry",
                    "redecide_period"})
AGENT = frozenset(t.name for t in TUNABLE) - RUNNER
# When an agent parameter's change takes effect (the runner's apply at once).
NEXT_GOAL = "applies from the next goal"


def runner_config(values: Mapping[str, Any]) -> RunnerConfig:
    """The goal runner's timeouts from parameter values."""
    return RunnerConfig(sync_timeout=float(values["sync_timeout"]),
                        step_timeout=float(values["step_timeout"]),
                        query_retry=float(values["query_retry"]),
                        action_retry=float(values["action_retry"]),
                        redecide_period=float(values["redecide_period"]))


def agent_config(values: Mapping[str, Any], use_vision_endpoint: bool,
                 endpoint: VisionEndpointConfig, robot: RobotDescription = DEFAULT_ROBOT,
                 continuous: bool = False) -> AgentConfig:
    """Algorithm 1's configuration from parameter values (ValueError when one is invalid);
    verification projects candidates with ``robot``'s camera; ``continuous``: motions for a
    path follower instead of discrete actions."""
    v = values
    scoring = ScoringConfig(
        a_d=v["a_d"], a_s=v["a_s"], a_f=v["a_f"], sigma_d=v["sigma_d"], sigma_s=v["sigma_s"],
        sigma_f=v["sigma_f"], d_th=v["d_th"], use_distance=v["use_distance"],
        use_semantic=v["use_semantic"], use_footprint=v["use_footprint"],
        choice=Choice(v["frontier_choice"]), temperature=v["softmax_temperature"])
    return AgentConfig(
        max_steps=v["max_steps"], look_around_turns=v["look_around_turns"],
        goal_radius=v["goal_radius"], target_step_cap=v["target_step_cap"],
        frontier_policy=FrontierPolicy(v["frontier_policy"]), scoring=scoring,
        use_verification=v["use_verification"], search_unsearched=v["search_unsearched"],
        reapproach_attempts=v["reapproach_attempts"], continuous=continuous,
        follower=FollowerConfig(planner=PlannerConfig(
            clearance=float(v["path_clearance"]) if continuous else 0.0)),
        turn_speed=float(v["turn_speed"]),
        verification=VerificationConfig(
            omega=v["omega"], threshold=v["verify_threshold"], min_phi=v["verify_min_phi"],
            look_down=v["verify_look_down"], use_vision_endpoint=use_vision_endpoint,
            endpoint=endpoint, phi_at_candidate=v["verify_at_candidate"],
            approach_frames=v["verify_approach_frames"],
            approach_range=v["verify_approach_range"],
            hfov=robot.sensor.hfov, camera_yaw=robot.camera.yaw))

