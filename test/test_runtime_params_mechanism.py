"""The runtime-parameter table (oval_ros.node_kit.runtime_params) on an in-process node:
valid changes are built and applied, a build's refusal leaves everything as it was, ranges
and read-only are rclpy's refusals, and a writable parameter nothing applies fails the
start. Plus the core setters the nodes apply through (scheduler rate limit)."""

from __future__ import annotations

import time
from collections.abc import Iterator, Mapping
from typing import Any

import pytest
import rclpy
from conftest import wait_until
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter

from oval_ros.node_kit.common import declare
from oval_ros.node_kit.runtime_params import (
    READ_ONLY,
    RUNTIME,
    RuntimeParameters,
    check_declared,
    fixed,
)
from oval_ros.perception.scheduler import RequestScheduler


@pytest.fixture
def node() -> Iterator[Node]:
    context = Context()
    rclpy.init(context=context)
    made = Node("runtime_params_test", context=context)
    yield made
    made.destroy_node()
    rclpy.shutdown(context=context)


def band(v: Mapping[str, Any]) -> tuple[float, float]:
    if not v["low"] < v["high"]:
        raise ValueError(f"low {v['low']} must be below high {v['high']}")
    return float(v["low"]), float(v["high"])


def test_changes_are_built_validated_and_applied(node: Node) -> None:
    applied: list[tuple[float, float]] = []
    params = RuntimeParameters(node)
    params.declare("low", 1.0, "lower edge", 0.0, 10.0, "applies from the next frame")
    params.declare("high", 5.0, "upper edge", 0.0, 10.0)
    assert params.bind(["low", "high"], band, applied.append) == (1.0, 5.0)
    assert fixed(node, "size", 3, "grid side", "sizes the grid at start", 1, 9) == 3
    params.seal()
    described = node.describe_parameters(["low", "high", "size"])
    assert described[0].description == f"lower edge; {RUNTIME}applies from the next frame"
    assert described[1].description.endswith(f"{RUNTIME}applies at once")
    assert described[2].read_only and described[2].description.endswith(
        f"{READ_ONLY}sizes the grid at start")

    assert node.set_parameters([Parameter("high", value=8.0)])[0].successful
    assert applied == [(1.0, 8.0)] and params.values["high"] == 8.0

    crossed = node.set_parameters([Parameter("low", value=9.0)])[0]
    assert not crossed.successful and "below high 8.0" in crossed.reason
    assert node.get_parameter("low").value == 1.0 and applied == [(1.0, 8.0)]

    beyond = node.set_parameters([Parameter("low", value=11.0)])[0]
    assert not beyond.successful and node.get_parameter("low").value == 1.0
    locked = node.set_parameters([Parameter("size", value=4)])[0]
    assert not locked.successful and "read-only" in locked.reason

    # One atomic request: both or neither.
    both = node.set_parameters_atomically([Parameter("high", value=9.5),
                                           Parameter("low", value=9.0)])
    assert both.successful and applied[-1] == (9.0, 9.5)
    neither = node.set_parameters_atomically([Parameter("high", value=2.0),
                                              Parameter("low", value=3.0)])
    assert not neither.successful and applied[-1] == (9.0, 9.5)
    assert node.get_parameter("high").value == 9.5


def test_a_writable_parameter_nothing_applies_fails_the_start(node: Node) -> None:
    params = RuntimeParameters(node)
    params.declare("gain", 1.0, "a gain", 0.0, 2.0)
    with pytest.raises(RuntimeError, match="gain"):
        params.seal()
    params.bind(["gain"], lambda v: v["gain"], lambda _: None)
    params.seal()
    declare(node, "forgotten", 0.5, "declared writable, read once", 0.0, 1.0)
    with pytest.raises(RuntimeError, match="forgotten"):
        check_declared(node)
    with pytest.raises(KeyError, match="undeclared"):
        params.bind(["undeclared"], lambda v: v, lambda _: None)


def test_scheduler_rate_limit_changes_from_the_next_start() -> None:
    started: list[int] = []

    def work(job: int) -> int:
        started.append(job)
        return job

    def tick() -> None:
        time.sleep(0.01)

    scheduler: RequestScheduler[int, int] = RequestScheduler(work, lambda _: None,
                                                             min_period=60.0)
    try:
        scheduler.submit(1)
        assert wait_until(lambda: started == [1], 5.0, tick)
        scheduler.submit(2)  # waits out the 60 s rate limit
        assert not wait_until(lambda: len(started) > 1, 0.3, tick)
        with pytest.raises(ValueError):
            scheduler.set_min_period(-1.0)
        scheduler.set_min_period(0.0)
        assert wait_until(lambda: started == [1, 2], 5.0, tick)
    finally:
        scheduler.close()
