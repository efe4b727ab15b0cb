"""An action server for a node's own goals: accepted by the node's rule, ended by the node.

rclpy hands a goal over in three callbacks: the goal callback (the request), the accepted
callback (its handle) and the execute callback. :class:`GoalAction` joins them for a node
whose goals run from acceptance to an end the node decides: ``accept(request)`` makes the
node's goal (None rejects the request), ``attach(goal, handle)`` gives the goal its handle
and returns the Future the node sets to the result, and the execute callback awaits that
Future (a coroutine: no executor thread waits) and completes the handle as
``end(result, cancel_requested)`` says. ``cancel(handle)`` decides a cancel request.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from enum import Enum
from typing import Any, Generic, TypeVar

from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.callback_groups import CallbackGroup
from rclpy.node import Node
from rclpy.task import Future

G = TypeVar("G")


class End(Enum):
    """How an ended goal's handle completes."""

    SUCCEED = "succeed"
    CANCELED = "canceled"
    ABORT = "abort"


class GoalAction(Generic[G]):
    """One action server whose goals are the node's (see the module docstring)."""

    def __init__(self, node: Node, action_type: Any, name: str, *,
                 accept: Callable[[Any], G | None],
                 attach: Callable[[G, ServerGoalHandle], Future],
                 cancel: Callable[[ServerGoalHandle], bool],
                 end: Callable[[Any, bool], End], missing: Callable[[], Any],
                 callback_group: CallbackGroup | None = None) -> None:
        self._accept, self._attach, self._cancel = accept, attach, cancel
        self._end, self._missing = end, missing
        self._lock = threading.Lock()
        # Accepted goals, keyed by id() of their request until the handle exists (rclpy
        # passes the same request object with it), then by goal UUID until executed.
        self._unclaimed: dict[int, G] = {}
        self._claimed: dict[bytes, Future] = {}
        self.server = ActionServer(
            node, action_type, name, self._execute, goal_callback=self._on_goal,
            handle_accepted_callback=self._on_accepted, cancel_callback=self._on_cancel,
            callback_group=callback_group)

    def _on_goal(self, request: Any) -> GoalResponse:
        goal = self._accept(request)
        if goal is None:
            return GoalResponse.REJECT
        with self._lock:
            self._unclaimed[id(request)] = goal
        return GoalResponse.ACCEPT

    def _on_accepted(self, handle: ServerGoalHandle) -> None:
        with self._lock:
            goal = self._unclaimed.pop(id(handle.request), None)
            if goal is not None:
                self._claimed[bytes(handle.goal_id.uuid)] = self._attach(goal, handle)
        handle.execute()

    async def _execute(self, handle: ServerGoalHandle) -> Any:
        """Wait (without a thread) for the goal's end and complete the handle by it."""
        with self._lock:
            done = self._claimed.pop(bytes(handle.goal_id.uuid), None)
        if done is None:  # cannot happen unless the server is driven from elsewhere
            handle.abort()
            return self._missing()
        result = await done
        end = self._end(result, handle.is_cancel_requested)
        if end is End.SUCCEED:
            handle.succeed()
        elif end is End.CANCELED:
            handle.canceled()
        else:
            handle.abort()
        return result

    def _on_cancel(self, handle: ServerGoalHandle) -> CancelResponse:
        return CancelResponse.ACCEPT if self._cancel(handle) else CancelResponse.REJECT
