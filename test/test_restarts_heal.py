"""Process level: a node SIGKILLed and restarted, the others left running, and the graph
finds objects again.

The first request after the restart is a goal to the navigation node (a goal must make
steps): it needs a fresh frame from the restarted simulator or labeller, the restarted
mapping's map and the restarted memory's answer. DDS lists a SIGKILLed server until its
lease runs out, so the navigation's first memory/query may go to the dead memory node and
be lost; the runner asks again (``query_retry``). After a simulator restart its stamps
begin again at 0: the other nodes detect that time went back and resynchronise.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator
from pathlib import Path

import pytest

from oval_testing.fuzz_graph import FuzzGraph, default_env

VICTIMS = ["memory", "mapping", "sim_bridge", "auto_labeller", "navigation"]


@pytest.fixture(scope="module")
def graph(tmp_path_factory: pytest.TempPathFactory) -> Iterator[FuzzGraph]:
    g = FuzzGraph(Path(tmp_path_factory.mktemp("restarts")), 3,
                  default_env(int(os.environ["ROS_DOMAIN_ID"])), deep=True, goals=False,
                  params={"memory": ["use_embedding:=false"],
                          "navigation": ["query_retry:=2.0"]})
    try:
        g.start()
        before = g.health(["navigation"])
        assert not before["navigation"], f"unhealthy before any restart: {before}"
        yield g
    finally:
        g.close()


@pytest.mark.parametrize("victim", VICTIMS)
def test_graph_works_again_after_a_node_is_killed_and_restarted(
    graph: FuzzGraph, victim: str
) -> None:
    node = graph.nodes[victim]
    assert node.proc is not None
    log_start = node.log_size()
    node.proc.send_signal(signal.SIGKILL)
    node.proc.wait(timeout=10)
    assert graph.ensure_alive() == [victim]
    # A goal through the whole graph. The restarted node's first publications may be
    # older than those the navigation applied (sensor streams keep their last frames for
    # late subscribers): refused as stale, counted, no problem.
    problems = graph.health(["navigation"], stale_ok=True)
    assert not problems["navigation"], (
        f"after restarting {victim}: {problems['navigation']}\n"
        f"--- navigation log\n{graph.nodes['navigation'].log_text()[-3000:]}\n"
        f"--- {victim} log\n{node.log_text(log_start)[-2000:]}")
