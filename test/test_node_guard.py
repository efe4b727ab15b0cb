"""The last-resort callback guard and the drop-log period of oval_ros.node_kit.common."""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any

import pytest
import rclpy
from oval_interfaces.srv import ExecuteAction, RequestGoal
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import String

from oval_ros.node_kit.common import (
    CALLBACK_ERROR,
    DROP_LOG_PERIOD_ENV,
    DropCounter,
    drop_log_period,
    failed_response,
    guard_callback,
    guard_service,
)


@pytest.fixture
def node() -> Iterator[Node]:
    context = Context()
    rclpy.init(context=context)
    n = rclpy.create_node("guard_test", context=context)
    yield n
    n.destroy_node()
    context.try_shutdown()


def test_a_raising_subscription_callback_is_counted_not_raised(node: Node) -> None:
    drops = DropCounter(node)
    seen: list[str] = []

    def callback(msg: String) -> None:
        if msg.data == "bad":
            raise ValueError("cannot take this")
        seen.append(msg.data)
    guarded = guard_callback(drops, "chatter", callback)
    guarded(String(data="bad"))
    guarded(String(data="good"))
    guarded(String(data="bad"))
    assert seen == ["good"]
    assert drops.counts == {CALLBACK_ERROR: 2}
    assert guarded.__name__ == "callback"  # wraps keeps the callback's identity


def test_the_executor_keeps_spinning_past_a_raising_callback(node: Node) -> None:
    drops = DropCounter(node)
    seen: list[str] = []

    def callback(msg: String) -> None:
        seen.append(msg.data)
        if msg.data == "0":
            raise RuntimeError("a bug")
    node.create_subscription(String, "guard_topic", guard_callback(drops, "t", callback), 10)
    pub = node.create_publisher(String, "guard_topic", 10)
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    deadline = time.monotonic() + 20.0
    while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    pub.publish(String(data="0"))
    pub.publish(String(data="1"))
    while len(seen) < 2 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)  # would raise RuntimeError unguarded
    executor.shutdown()
    assert seen == ["0", "1"] and drops.counts[CALLBACK_ERROR] == 1


def test_a_raising_service_callback_answers_failed(node: Node) -> None:
    drops = DropCounter(node)

    def broken(request: Any, response: Any) -> Any:
        response.message = "half written"
        raise KeyError("missing")

    def fine(request: Any, response: Any) -> Any:
        response.success, response.message = True, "ok"
        return response
    answer = guard_service(drops, "sim/step", broken)(ExecuteAction.Request(),
                                                      ExecuteAction.Response())
    assert isinstance(answer, ExecuteAction.Response) and not answer.success
    assert answer.message.startswith("internal error in sim/step: KeyError")
    ok = guard_service(drops, "sim/step", fine)(ExecuteAction.Request(), ExecuteAction.Response())
    assert ok.success and ok.message == "ok"
    assert drops.counts[CALLBACK_ERROR] == 1


def test_async_service_callbacks_are_guarded_as_coroutines(node: Node) -> None:
    drops = DropCounter(node)

    async def broken(request: Any, response: Any) -> Any:
        raise ValueError("no")
    guarded = guard_service(drops, "execute", broken)
    coroutine = guarded(ExecuteAction.Request(), ExecuteAction.Response())
    with pytest.raises(StopIteration) as done:
        coroutine.send(None)
    assert not done.value.value.success and "ValueError: no" in done.value.value.message
    assert drops.counts[CALLBACK_ERROR] == 1


def test_failed_response_uses_accepted_and_reason_where_those_exist() -> None:
    answer = failed_response(RequestGoal.Response(accepted=True, goal_id="x"), "broken")
    assert not answer.accepted and answer.reason == "broken" and answer.goal_id == ""


@pytest.mark.parametrize("value,period", [("0", 0.0), ("2.5", 2.5), ("x", 5.0), ("-1", 5.0),
                                          ("nan", 5.0), (None, 5.0)])
def test_the_drop_log_period_comes_from_the_environment(
    monkeypatch: pytest.MonkeyPatch, value: str | None, period: float
) -> None:
    if value is None:
        monkeypatch.delenv(DROP_LOG_PERIOD_ENV, raising=False)
    else:
        monkeypatch.setenv(DROP_LOG_PERIOD_ENV, value)
    assert drop_log_period() == period
