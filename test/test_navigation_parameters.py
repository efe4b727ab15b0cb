"""Runtime parameter changes on the navigation node: refused with a reason, or applied.

The node runs alone; the probe stands in for the memory's query service, and there is no
action service, so a goal's first action (a STOP fetching a frame) times out after
``step_timeout`` — which shows that a runtime change of it is applied.
"""

from __future__ import annotations

import time
from typing import Any

from conftest import Probe, Processes, executable
from oval_interfaces.msg import NavigationStatus
from oval_interfaces.srv import QueryMemory, RequestGoal
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.parameter import Parameter, parameter_value_to_python

from oval_ros import qos


def set_params(probe: Probe, client: Any, **values: Any) -> Any:
    request = SetParameters.Request(
        parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
    return probe.call(client, request).results


def get_param(probe: Probe, client: Any, name: str) -> Any:
    values = probe.call(client, GetParameters.Request(names=[name])).values
    return parameter_value_to_python(values[0])


def answer_query(request: QueryMemory.Request,
                 response: QueryMemory.Response) -> QueryMemory.Response:
    response.success, response.message = True, f"{request.goal}: lexicon"
    response.terms, response.synonym_sources = [request.goal], ["goal"]
    return response


def test_read_only_and_invalid_values_are_refused_valid_ones_applied(
    processes: Processes, probe: Probe
) -> None:
    processes.start([executable("navigation")], "navigation")
    node = probe.node
    setter = node.create_client(SetParameters, "/navigation/set_parameters")
    getter = node.create_client(GetParameters, "/navigation/get_parameters")
    for name, value in (("seed", 7), ("action_service", "base_controller/execute"),
                        ("robot.radius", 0.3), ("inflation_margin", 0.1),
                        ("min_share", 0.5), ("use_vision_endpoint", True)):
        result = set_params(probe, setter, **{name: value})[0]
        assert not result.successful and "read-only" in result.reason, (name, result.reason)
    bad = set_params(probe, setter, frontier_choice="bogus")[0]
    assert not bad.successful and "bogus" in bad.reason
    assert get_param(probe, getter, "frontier_choice") == "argmax", "a refusal changes nothing"
    assert not set_params(probe, setter, sync_timeout=0.01)[0].successful  # out of range
    assert not set_params(probe, setter, max_steps="many")[0].successful  # wrong type
    ok = set_params(probe, setter, a_s=0.8, frontier_policy="score", step_timeout=1.0)
    assert all(r.successful for r in ok), [r.reason for r in ok]
    assert get_param(probe, getter, "a_s") == 0.8

    node.create_service(QueryMemory, "memory/query", answer_query)
    statuses: list[NavigationStatus] = []
    node.create_subscription(NavigationStatus, "navigation/status", statuses.append,
                             qos.LATCHED)
    request = node.create_client(RequestGoal, "navigation/request_goal")
    began = time.monotonic()
    assert not probe.call(request, RequestGoal.Request(goal="  ")).accepted  # may go twice
    assert probe.call(request, RequestGoal.Request(goal="cup"), resend=None).accepted
    assert probe.wait(lambda: bool(statuses) and statuses[-1].state == NavigationStatus.STATE_DONE,
                      25.0), processes.log_text("navigation")[-2000:]
    done = statuses[-1]
    assert done.outcome == "error" and "no answer from sim/step" in done.message
    assert time.monotonic() - began < 20.0, "the 30 s default, not the 1 s set at runtime"
    assert done.terms == ["cup"]
    assert "applies from the next goal" in processes.log_text("navigation")
