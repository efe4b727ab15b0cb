"""run_node: a Ctrl-C racing with start-up is a clean stop; a real error still surfaces; the
executor OVAL_EXECUTOR names spins the node's callbacks until Ctrl-C."""

from __future__ import annotations

import os
import signal
import threading
from typing import Any

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import String
from std_srvs.srv import Trigger

from oval_ros.node_kit.common import EXECUTOR_ENV, default_executor, run_node


def test_error_after_shutdown_is_a_clean_stop() -> None:
    built: list[bool] = []

    def interrupted_while_building() -> Node:
        node = Node("starting")
        rclpy.shutdown()  # what a Ctrl-C does while the constructor still runs
        node.create_publisher(String, "chatter", 1).publish(String(data="x"))
        built.append(True)
        return node

    run_node(interrupted_while_building, [])
    assert not built and not rclpy.ok()


def test_error_while_running_is_raised() -> None:
    def broken() -> Node:
        raise ValueError("bad parameter")

    with pytest.raises(ValueError, match="bad parameter"):
        run_node(broken, [])
    assert not rclpy.ok()


@pytest.mark.parametrize(("name", "kind"), [("", "EventsExecutor"), ("events", "EventsExecutor"),
                                            ("single_threaded", "SingleThreadedExecutor")])
def test_the_executor_is_the_one_named(monkeypatch: pytest.MonkeyPatch, name: str,
                                       kind: str) -> None:
    monkeypatch.setenv(EXECUTOR_ENV, name)
    context = Context()
    rclpy.init(context=context)
    try:
        executor = default_executor(context)
        assert type(executor).__name__ == kind  # the pinned rclpy has the EventsExecutor
        assert kind == "EventsExecutor" or isinstance(executor, SingleThreadedExecutor)
        executor.shutdown()
    finally:
        context.try_shutdown()


def test_a_node_the_events_executor_cannot_serve_keeps_the_python_one(
    monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv(EXECUTOR_ENV, raising=False)
    context = Context()
    rclpy.init(context=context)

    async def coroutine_service(request: Trigger.Request, response: Trigger.Response) -> Any:
        return response

    try:
        plain = Node("plain", context=context)
        plain.create_service(Trigger, "sync", lambda _, response: response)
        guarded = Node("guarded", context=context)
        guarded.create_guard_condition(lambda: None)
        awaiting = Node("awaiting", context=context)
        awaiting.create_service(Trigger, "async", coroutine_service)
        kinds = {n.get_name(): type(default_executor(context, n)).__name__
                 for n in (plain, guarded, awaiting)}
        assert kinds == {"plain": "EventsExecutor", "guarded": "SingleThreadedExecutor",
                         "awaiting": "SingleThreadedExecutor"}
    finally:
        context.try_shutdown()


def test_an_unknown_executor_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(EXECUTOR_ENV, "multi")
    with pytest.raises(ValueError, match="events, single_threaded"):
        default_executor()


@pytest.mark.parametrize("name", ["events", "single_threaded"])
def test_callbacks_run_until_ctrl_c(monkeypatch: pytest.MonkeyPatch, name: str) -> None:
    monkeypatch.setenv(EXECUTOR_ENV, name)
    heard: list[str] = []

    class Echo(Node):
        """Publishes to itself; Ctrl-C (a real SIGINT) after the third message it hears."""

        def __init__(self) -> None:
            super().__init__("echo")
            self.pub = self.create_publisher(String, "chatter", 10)
            self.create_subscription(String, "chatter", self.on_message, 10)
            self.create_timer(0.02, lambda: self.pub.publish(String(data=str(len(heard)))))

        def on_message(self, msg: String) -> None:
            heard.append(msg.data)
            if len(heard) == 3:
                os.kill(os.getpid(), signal.SIGINT)

    previous = signal.getsignal(signal.SIGINT)
    # An executor that never ran the callbacks would spin on: Ctrl-C anyway after 10 s.
    backstop = threading.Timer(10.0, os.kill, (os.getpid(), signal.SIGINT))
    backstop.start()
    try:
        run_node(Echo, [])
    finally:
        backstop.cancel()
        signal.signal(signal.SIGINT, previous)
    assert len(heard) >= 3 and not rclpy.ok()
