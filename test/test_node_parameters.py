"""Every node declares exactly the parameters its config/*.yaml ships, with those values."""

from __future__ import annotations

import pytest
import yaml
from conftest import ROOT, Probe, Processes, executable
from rcl_interfaces.srv import GetParameters, ListParameters
from rclpy.parameter import parameter_value_to_python

NODES = ["sim_bridge", "auto_labeller", "mapping", "memory", "navigation", "base_controller",
         "detector"]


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
    assert declared == sorted(shipped), processes.log_text(name)
    getter = probe.node.create_client(GetParameters, f"/{name}/get_parameters")
    values = probe.call(getter, GetParameters.Request(names=declared)).values
    for key, value in zip(declared, values, strict=True):
        assert parameter_value_to_python(value) == pytest.approx(shipped[key]), key
