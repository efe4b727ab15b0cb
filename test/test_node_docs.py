"""docs/parameters.md, the interface tables of docs/nodes.md and the node-graph pictures of
README.md are what oval_ros.mission.node_docs renders from the nodes themselves (each node
class instantiated with its graph's arguments, discovery off), so the docs cannot drift."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from conftest import ROOT

from oval_ros.mission.node_docs import NodeFacts, render_mermaid, replace_between


def test_committed_docs_are_the_rendering_of_the_nodes() -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-m", "oval_ros.mission.node_docs", "--check"],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, (out.stdout + out.stderr)[-4000:]


def test_mermaid_chains_publishers_topics_and_readers() -> None:
    driver_fed = NodeFacts("mapping", publishes={"/map": "nav_msgs/msg/OccupancyGrid"},
                           subscribes={"/oakd/depth": "sensor_msgs/msg/Image"},
                           services={"/map/clear": "std_srvs/srv/Trigger"})
    reader = NodeFacts("navigation", subscribes={"/map": "nav_msgs/msg/OccupancyGrid"},
                       clients={"/map/clear": "std_srvs/srv/Trigger",
                                "/sim/step": "oval_interfaces/srv/ExecuteAction"})
    text = render_mermaid([driver_fed, reader])
    assert text.startswith("```mermaid\nflowchart LR\n") and text.endswith("```")
    assert '  mapping --> t0("/map"):::topic --> navigation' in text
    assert '  t1("/oakd/depth"):::external --> mapping' in text  # no publisher in the graph
    assert '  navigation -. "/map/clear" .-> mapping' in text
    assert "/sim/step" not in text  # its server is not in this graph


def test_replace_between_markers() -> None:
    text = "a\n<!-- graph:begin -->\nold\n<!-- graph:end -->\nb\n"
    assert replace_between(text, "graph", "new\n") == (
        "a\n<!-- graph:begin -->\nnew\n<!-- graph:end -->\nb\n")
    with pytest.raises(ValueError, match="markers"):
        replace_between("no markers", "graph", "x")
