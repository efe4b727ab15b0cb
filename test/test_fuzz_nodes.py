"""Process level: every node started as the user starts it (installed executables, one
process each), 200 malformed inputs on every interface it consumes, then each consumer must
still be running and still serve a valid request.

One graph serves the whole file (oval_testing.fuzz_graph): sim_bridge with a world,
auto_labeller, mapping, memory, navigation, base_controller and a cmd_vel-mode sim_bridge
under /drive, with the mission's parameters (reliable sensors). Each interface's stream is
seeded (SEED) and sent once; the tests of its consumers share the result. After a stream,
the checks of its consumers are: sim/step answers; a step's frame comes out of the labeller
and into the map and the memory (memory/load 'default' and map/clear answer first);
memory/query "cup" answers; navigation/request_goal "cup" is accepted or busy;
base_controller/execute answers; the cmd_vel simulator keeps publishing odometry. A node
that died or failed its check is restarted before the next stream, so each case stands on
its own. benchmarks/fuzz_nodes.py goes further (goals running during the streams, a goal
that must make steps as the navigation check, the text embedding on).

The longer run with counts per interface is benchmarks/fuzz_nodes.py.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest

from oval_testing.fuzz import FuzzLimits
from oval_testing.fuzz_graph import (
    TARGETS,
    FuzzGraph,
    Target,
    TargetReport,
    default_env,
    topic_message,
)

SEED = 1
COUNT = 200
# A quarter of the defaults (arrays up to 1 MB, lists of 512, strings of 16 K characters):
# the same families, less time spent by the nodes on each huge message.
LIMITS = FuzzLimits(max_bytes=1 << 20, max_items=512, max_string=16384)

@pytest.fixture(scope="module")
def graph(tmp_path_factory: pytest.TempPathFactory) -> Iterator[FuzzGraph]:
    # The module's graph runs on the domain the file starts with (conftest changes the
    # variable per test afterwards; the processes and the probe keep theirs).
    # Within the file's time budget: no goal runs during the streams, the navigation check
    # is a goal request answered (the benchmark runs goals and checks they make steps),
    # and goals are not matched by text embedding (a second or more per unknown goal on a
    # loaded machine; the benchmark keeps it on).
    g = FuzzGraph(Path(tmp_path_factory.mktemp("fuzz")), SEED,
                  default_env(int(os.environ["ROS_DOMAIN_ID"])), deep=False, goals=False,
                  params={"memory": ["use_embedding:=false"]}, limits=LIMITS)
    try:
        g.start()
        baseline = g.health(list(g.nodes))
        assert not any(baseline.values()), f"unhealthy before any fuzz: {baseline}"
        yield g
    finally:
        g.close()


_RESULTS: dict[str, TargetReport] = {}


def fuzzed(graph: FuzzGraph, target: Target) -> TargetReport:
    """The target's stream and checks, run once for all its consumers' tests."""
    if target.name not in _RESULTS:
        graph.ensure_alive()
        report = graph.run(target, COUNT)
        graph.ensure_alive()  # a node that died is back for the checks (the death counts)
        report.unhealthy = {n: why for n, why in graph.health(target.nodes).items() if why}
        graph.recover(list(report.unhealthy))
        _RESULTS[target.name] = report
    return _RESULTS[target.name]


@pytest.mark.parametrize("target,node", [
    pytest.param(t, n, id=f"{t.name.strip('/')}-{n}") for t in TARGETS for n in t.nodes])
def test_node_survives_malformed_inputs_and_still_serves(
    graph: FuzzGraph, target: Target, node: str
) -> None:
    report = fuzzed(graph, target)
    notes = "\n".join(report.crash_notes)
    assert report.tried == COUNT, f"stream stopped after {report.tried}: {notes}"
    assert not report.crashes[node], f"{node} died {report.crashes[node]} times:\n{notes}"
    assert not report.unhealthy.get(node), f"{node} after the stream: {report.unhealthy[node]}"
    # The last-resort guard kept the node alive, but an exception it caught is a bug (one
    # left the memory half-merged, failing every later frame).
    guarded = report.drops.get(node, {}).get("callback_error", 0)
    assert not guarded, f"{node}: {guarded} callbacks raised (see its log's tracebacks)"
    if target.kind in ("service", "action"):
        assert report.unanswered == 0 and report.answered == COUNT, (
            f"{report.answered} answers, {report.unanswered} timeouts; slowest "
            f"{report.slowest[0]:.1f} s: {report.slowest[1]}")
    else:
        # The malformed messages were refused and counted, not silently taken.
        assert sum(report.drops[node].values()) > 0, report.drops


def test_streams_refuse_what_they_should() -> None:
    # Answers say no to malformed requests (a service that refused nothing would not
    # validate); Trigger and the clear requests carry nothing to validate.
    validated = [t.name for t in TARGETS if t.kind in ("service", "action")
                 and t.name not in ("map/clear", "memory/clear", "navigation/cancel")]
    ran = [n for n in validated if n in _RESULTS]
    if not ran:
        pytest.skip("run with the stream tests")
    refused = {n: _RESULTS[n].refused for n in ran}
    assert all(v > 0 for v in refused.values()), refused
    assert all(_RESULTS[n].refused < COUNT for n in ran if n in (
        "sim/reset", "memory/load", "memory/query", "navigation/request_goal",
        "navigation/find_object")), "valid requests of the stream must still succeed"


def test_far_future_map_and_memory_do_not_poison_the_navigation(graph: FuzzGraph) -> None:
    graph.ensure_alive()
    far = graph.next_stamp() + 10**6 * 10**9  # 1e6 s ahead of the simulator's time
    graph.publish_once("map", topic_message("map", far))
    graph.publish_once("memory/entries", topic_message("memory/entries", far))
    try:
        problems = graph.health(["navigation"], deep=True)  # a goal must make steps
    finally:
        graph.recover(["navigation"])
    assert not problems["navigation"], problems["navigation"]


def test_every_node_exits_cleanly(graph: FuzzGraph) -> None:
    graph.ensure_alive()
    codes = graph.close()
    assert codes == dict.fromkeys(graph.nodes, 0), codes
