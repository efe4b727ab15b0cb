"""The navigation node's runtime parameter table and its two builders (no ROS)."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import pytest

from oval_ros.mapping.scoring import Choice
from oval_ros.navigation.agent import AgentConfig, FrontierPolicy
from oval_ros.navigation.tunables import AGENT, RUNNER, TUNABLE, agent_config, runner_config
from oval_ros.navigation.vision_endpoint import VisionEndpointConfig
from oval_ros.robot import DEFAULT_ROBOT

DEFAULTS: dict[str, Any] = {t.name: t.default for t in TUNABLE}
ENDPOINT = VisionEndpointConfig(base_url="http://x", model="m", timeout=5.0)


def test_the_table_is_split_into_runner_and_agent() -> None:
    names = [t.name for t in TUNABLE]
    assert len(names) == len(set(names)) == 34
    assert RUNNER | AGENT == set(names) and not RUNNER & AGENT
    assert RUNNER == {"sync_timeout", "step_timeout", "query_retry", "action_retry",
                      "redecide_period"}
    for t in TUNABLE:
        assert t.description and (t.low is None) == (t.high is None), t.name
        if t.low is not None:
            assert t.low <= t.default <= t.high, t.name
        else:
            assert isinstance(t.default, bool | str), t.name


def test_runner_config_from_values() -> None:
    config = runner_config({**DEFAULTS, "step_timeout": 7, "query_retry": 1.5,
                            "redecide_period": 1})
    assert (config.sync_timeout, config.step_timeout, config.query_retry,
            config.action_retry, config.redecide_period) == (10.0, 7.0, 1.5, 10.0, 1.0)
    assert isinstance(config.step_timeout, float)


def test_the_motion_mode_reaches_the_agent() -> None:
    assert not agent_config(DEFAULTS, False, ENDPOINT).continuous
    assert agent_config(DEFAULTS, False, ENDPOINT, DEFAULT_ROBOT, True).continuous


def test_agent_config_from_values() -> None:
    values = {**DEFAULTS, "frontier_choice": "softmax", "frontier_policy": "nearest",
              "a_s": 2.0, "max_steps": 40, "omega": 0.7, "verify_look_down": False}
    config = agent_config(values, True, ENDPOINT)
    assert config.scoring.choice is Choice.SOFTMAX and config.scoring.a_s == 2.0
    assert config.frontier_policy is FrontierPolicy.NEAREST and config.max_steps == 40
    v = config.verification
    assert (v.omega, v.threshold, v.min_phi, v.look_down) == (0.7, 0.4, 0.0, False)
    assert v.use_vision_endpoint and v.endpoint == ENDPOINT


def test_the_search_switches_and_the_robots_camera_reach_the_agent() -> None:
    # The table's defaults are the agent's.
    assert agent_config(DEFAULTS, False, VisionEndpointConfig()) == AgentConfig()
    narrow = dataclasses.replace(DEFAULT_ROBOT, sensor=dataclasses.replace(
        DEFAULT_ROBOT.sensor, hfov=math.radians(60.0)))
    values = {**DEFAULTS, "search_unsearched": False, "reapproach_attempts": 2,
              "verify_at_candidate": True, "verify_approach_frames": 12,
              "verify_approach_range": 2.0}
    config = agent_config(values, False, ENDPOINT, narrow)
    assert not config.search_unsearched and config.reapproach_attempts == 2
    assert config.verification.phi_at_candidate
    assert (config.verification.approach_frames, config.verification.approach_range) == (12, 2.0)
    assert config.verification.hfov == pytest.approx(math.radians(60.0))


@pytest.mark.parametrize(("name", "value"), [("frontier_choice", "greedy"),
                                             ("frontier_policy", "random")])
def test_an_unknown_choice_is_refused(name: str, value: str) -> None:
    with pytest.raises(ValueError):
        agent_config({**DEFAULTS, name: value}, False, ENDPOINT)
