"""What every node shares: declared parameters, counted drops, a last-resort guard for
callbacks, and a clean main()."""

from __future__ import annotations

import faulthandler
import functools
import gc
import inspect
import math
import os
import signal
import sys
import threading
import time
import traceback
from collections import Counter
from collections.abc import Callable
from types import FrameType
from typing import Any, TypeVar

import rclpy
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
)
from rclpy.context import Context
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

# Seconds between two warnings of one drop reason; the environment variable
# OVAL_DROP_LOG_PERIOD overrides it (0 logs every drop, each with its running count: what
# benchmarks/fuzz_nodes.py counts refusals from).
DROP_LOG_PERIOD_S = 5.0
DROP_LOG_PERIOD_ENV = "OVAL_DROP_LOG_PERIOD"
# The drop reason of a callback that raised (see guard_callback / guard_service).
CALLBACK_ERROR = "callback_error"

Response = TypeVar("Response")


def drop_log_period() -> float:
    """The drop-warning period: OVAL_DROP_LOG_PERIOD when it is a number >= 0, else 5 s."""
    try:
        period = float(os.environ.get(DROP_LOG_PERIOD_ENV, DROP_LOG_PERIOD_S))
    except ValueError:
        return DROP_LOG_PERIOD_S
    return period if math.isfinite(period) and period >= 0.0 else DROP_LOG_PERIOD_S


def declare(
    node: Node,
    name: str,
    default: Any,
    description: str,
    low: float | None = None,
    high: float | None = None,
    read_only: bool = False,
) -> Any:
    """Declare a parameter with a descriptor (description and, for numbers, a range)."""
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if low is not None and high is not None:
        if isinstance(default, bool):
            raise TypeError(f"parameter {name}: a range makes no sense for a bool")
        if isinstance(default, int):
            descriptor.integer_range = [IntegerRange(from_value=int(low), to_value=int(high))]
        else:
            descriptor.floating_point_range = [
                FloatingPointRange(from_value=float(low), to_value=float(high))
            ]
    return node.declare_parameter(name, default, descriptor).value


class DropCounter:
    """Counts dropped inputs by reason and logs each reason at most once per period."""

    def __init__(self, node: Node, period_s: float | None = None) -> None:
        self._node = node
        self._period_s = drop_log_period() if period_s is None else period_s
        self.counts: Counter[str] = Counter()
        self._logged_at: dict[str, float] = {}
        # (callback, exception type) pairs whose traceback has been logged once.
        self._traced: set[tuple[str, str]] = set()

    def drop(self, reason: str, detail: str = "") -> None:
        """Record one dropped input; warn (rate-limited per reason) with the running count."""
        self.counts[reason] += 1
        # Throttled here, per reason: rclpy's throttle_duration_sec is per call site, so one
        # reason's warnings would silence every other reason's.
        now = time.monotonic()
        last = self._logged_at.get(reason)
        if last is None or now - last >= self._period_s:
            self._logged_at[reason] = now
            self._node.get_logger().warn(
                f"dropped input ({reason}): {detail} [{self.counts[reason]} so far]")

    def total(self) -> int:
        """All drops so far."""
        return sum(self.counts.values())

    def exception(self, where: str, err: Exception) -> None:
        """Count a callback that raised as a drop; the first time a callback raises a given
        exception type its traceback is logged as an error (it is a bug to fix)."""
        frames = traceback.extract_tb(err.__traceback__)
        at = f" at {frames[-1].filename}:{frames[-1].lineno}" if frames else ""
        key = (where, type(err).__name__)
        if key not in self._traced:
            self._traced.add(key)
            self._node.get_logger().error(
                f"{where} raised; input dropped, node kept running:\n"
                + "".join(traceback.format_exception(err)).rstrip())
        self.drop(CALLBACK_ERROR, f"{where}: {type(err).__name__}: {err}{at}")


def guard_callback(drops: DropCounter, where: str,
                   callback: Callable[..., Any]) -> Callable[..., None]:
    """Last resort for a subscription or timer callback: an exception it raises is logged,
    counted (:meth:`DropCounter.exception`) and its input dropped, instead of ending the
    executor's spin and with it the node. Validation belongs in the callback; this only
    keeps a missed case from killing the process."""

    @functools.wraps(callback)
    def guarded(*args: Any) -> None:
        try:
            callback(*args)
        except Exception as err:  # the last resort: anything the callback missed
            drops.exception(where, err)
    return guarded


def failed_response(response: Response, message: str) -> Response:
    """A fresh response of ``response``'s type that says it failed: ``success`` /
    ``accepted`` false and ``message`` / ``reason`` set, where the type has them."""
    fresh: Response = type(response)()
    for flag in ("success", "accepted"):
        if hasattr(fresh, flag):
            setattr(fresh, flag, False)
    for text in ("message", "reason"):
        if hasattr(fresh, text):
            setattr(fresh, text, message)
    return fresh


def guard_service(drops: DropCounter, where: str,
                  callback: Callable[[Any, Any], Any]) -> Callable[[Any, Any], Any]:
    """Last resort for a service callback (plain or ``async``): an exception it raises is
    logged and counted as in :func:`guard_callback`, and the caller gets an answer that says
    so (:func:`failed_response`) instead of no answer from a dead node."""

    def refuse(response: Any, err: Exception) -> Any:
        drops.exception(where, err)
        return failed_response(response, f"internal error in {where}: "
                               f"{type(err).__name__}: {err}")

    if inspect.iscoroutinefunction(callback):
        @functools.wraps(callback)
        async def guarded_async(request: Any, response: Any) -> Any:
            try:
                return await callback(request, response)
            except Exception as err:  # the last resort: anything the callback missed
                return refuse(response, err)
        return guarded_async

    @functools.wraps(callback)
    def guarded(request: Any, response: Any) -> Any:
        try:
            return callback(request, response)
        except Exception as err:  # the last resort: anything the callback missed
            return refuse(response, err)
    return guarded


class StopRequest:
    """SIGINT and SIGTERM as a request to stop, taken while the node is built, spins or is
    torn down: the handler only records it. Raising from the handler instead
    (KeyboardInterrupt) cuts whatever runs, rclpy's take_message too, where pybind11
    reports it as ``RuntimeError: Unable to convert call argument '0'``; and
    rclpy's own handler shuts the context down under a callback still publishing. Installing
    it also undoes an inherited SIG_IGN."""

    def __init__(self) -> None:
        self.signum: int | None = None
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._record)

    def _record(self, signum: int, _frame: FrameType | None) -> None:
        self.signum = signum

    @property
    def requested(self) -> bool:
        """Whether a stop signal has arrived."""
        return self.signum is not None


# Longest wait of one spin_once (s): a stop signal's handler runs once rcl_wait returns,
# so this bounds the time from Ctrl-C to the start of teardown. The executor's steady clock
# times it, so a node on simulator time sees Ctrl-C once /clock has stopped, too.
STOP_POLL_S = 0.1


# The executor every node spins: "events" (the default) is rclpy's C++ EventsExecutor
# where this rclpy has it (the pinned 7.1.6 does) and it can serve the node;
# "single_threaded" is rclpy's Python SingleThreadedExecutor, whose wait set is rebuilt in
# Python at every wake: over the mission's 219 steps the navigation node spent 15 ms of CPU
# a step on it instead of 9 (benchmarks/bench_system.py). rclpy 7.1's EventsExecutor
# serves coroutine actions but neither guard conditions (RuntimeError) nor coroutine
# services (TypeError): a node with either (the detector, the base controller) keeps the
# SingleThreadedExecutor.
EXECUTOR_ENV = "OVAL_EXECUTOR"
EXECUTORS = ("events", "single_threaded")


def events_can_serve(node: Node) -> bool:
    """Whether rclpy's EventsExecutor can run every callback of ``node``."""
    return not list(node.guards) and not any(
        inspect.iscoroutinefunction(s.callback) for s in node.services)


def default_executor(context: Context | None = None, node: Node | None = None) -> Executor:
    """The executor :data:`EXECUTOR_ENV` names (``events`` when unset) on ``context`` (the
    default context when None), for ``node`` when given; rclpy's SingleThreadedExecutor
    where this rclpy has no EventsExecutor or it cannot serve the node. An unknown name is
    a ValueError: a typo must not silently change how every node runs."""
    name = os.environ.get(EXECUTOR_ENV, "").strip() or EXECUTORS[0]
    if name not in EXECUTORS:
        raise ValueError(f"{EXECUTOR_ENV}={name!r}: expected one of {', '.join(EXECUTORS)}")
    if name == "events" and (node is None or events_can_serve(node)):
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:
            return SingleThreadedExecutor(context=context)
        return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def run_node(factory: Callable[[], Node], args: list[str] | None = None) -> None:
    """Init rclpy, spin the node until SIGINT, SIGTERM or external shutdown, then clean up.

    A stop signal at any moment (see :class:`StopRequest`) lets the running callback or
    the node's construction finish, then stops spinning; the node is destroyed while the
    context is still up (the base controller's final zero Twist goes out), and only then is
    the context shut down. So no callback ever meets a dead context and the process exits 0.
    """
    stop = StopRequest()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node: Node | None = None
    executor: Executor | None = None
    try:
        node = factory()
        executor = default_executor(node=node)
        executor.add_node(node)
        # The EventsExecutor returns from spin_once when the context is shut down
        # elsewhere instead of raising ExternalShutdownException: ok() ends that loop too.
        while not stop.requested and rclpy.ok():
            executor.spin_once(timeout_sec=STOP_POLL_S)
    except ExternalShutdownException:
        pass
    except Exception:
        if rclpy.ok():
            raise
    finally:
        # A rare hang in DDS teardown would keep the process alive after Ctrl-C. Past
        # TEARDOWN_LIMIT_S a Python timer exits 0 without waiting (nothing is lost: every
        # callback has returned, files are committed). A hang inside rmw holds the GIL,
        # which stops that timer: faulthandler's C thread then prints every thread's
        # traceback and exits 1, TEARDOWN_GRACE_S later.
        watchdog = threading.Timer(TEARDOWN_LIMIT_S, _abandon_teardown)
        watchdog.daemon = True
        watchdog.start()
        faulthandler.dump_traceback_later(TEARDOWN_LIMIT_S + TEARDOWN_GRACE_S, exit=True)
        try:
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
            # The last references to the context go here, so its DDS participant is
            # deleted while watched, not later at interpreter exit.
            node = executor = None
            gc.collect()
        finally:
            faulthandler.cancel_dump_traceback_later()
            watchdog.cancel()


# Longest wait for destroy_node + shutdown after spinning stopped (s); a healthy node takes
# about 0.3 s here.
TEARDOWN_LIMIT_S = 5.0
# Extra wait before the GIL-free watchdog ends a teardown hung inside rmw (s).
TEARDOWN_GRACE_S = 2.0


def _abandon_teardown() -> None:
    sys.stderr.write(f"[oval_ros] ROS teardown still running {TEARDOWN_LIMIT_S:g} s after "
                     "shutdown; exiting without it\n")
    sys.stderr.flush()
    os._exit(0)
