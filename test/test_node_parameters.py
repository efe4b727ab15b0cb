"""Every node declares exactly the parameters its config/*.yaml ships, with those values,
plus those defined in one place for all nodes: the robot (``robot.*``, oval_ros/robot.py),
the settings memory and navigation share, and a node's own settings whose default is a
robot parameter (their description says "default robot.<name>")."""

from __future__ import annotations

import re
from typing import Any

import pytest
import yaml
from conftest import ROOT, Probe, Processes, executable
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters
from rclpy.parameter import parameter_value_to_python

from oval_ros.node_kit.robot_params import declare_robot
from oval_ros.node_kit.shared_params import declare_shared_rule

NODES = ["sim_bridge", "auto_labeller", "mapping", "memory", "navigation", "base_controller",
         "detector", "sim_detection_server"]
DERIVED = re.compile(r"default (robot\.[a-z_.]+[a-z])")
SHARED = ("min_share", "share_step", "rejection_factor")


def one_place_defaults(probe: Probe) -> dict[str, Any]:
    """The robot's and the shared settings' parameters with their defaults, as the helpers
    every node calls declare them (on the probe's own node)."""
    declare_robot(probe.node)
    declare_shared_rule(probe.node)
    names = probe.node.list_parameters([], 0).names
    return {n: probe.node.get_parameter(n).value for n in names
            if n.startswith("robot.") or n in SHARED}


@pytest.mark.parametrize("name", NODES)
def test_config_matches_declared_parameters(
    name: str, processes: Processes, probe: Probe
) -> None:
    config_file = ROOT / "config" / f"{name}.yaml"
    shipped = yaml.safe_load(config_file.read_text())["/**"]["ros__parameters"]
    processes.start([executable(name), "--ros-args", "--params-file", str(config_file)], name)
    lister = probe.node.create_client(ListParameters, f"/{name}/list_parameters")
    names = probe.call(lister, ListParameters.Request()).result.names
    declared = sorted(set(names) - {"use_sim_time", "start_type_description_service"})
    expected = one_place_defaults(probe)
    describer = probe.node.create_client(DescribeParameters, f"/{name}/describe_parameters")
    descriptors = probe.call(describer, DescribeParameters.Request(names=declared)).descriptors
    derived = {d.name: m.group(1) for d in descriptors
               if (m := DERIVED.search(d.description)) and d.name not in expected}
    own = sorted(set(declared) - set(expected) - set(derived))
    assert own == sorted(shipped), processes.log_text(name)
    assert not set(shipped) & set(expected), "a node's file copies the robot or shared ones"
    getter = probe.node.create_client(GetParameters, f"/{name}/get_parameters")
    values = probe.call(getter, GetParameters.Request(names=declared)).values
    actual = {k: parameter_value_to_python(v) for k, v in zip(declared, values, strict=True)}
    for key in own:
        assert actual[key] == pytest.approx(shipped[key]), key
    for key, source in derived.items():
        assert source in expected, (key, source)
        assert actual[key] == pytest.approx(actual.get(source, expected[source])), key
    for key in set(declared) & set(expected):
        assert actual[key] == pytest.approx(expected[key]), key
