"""One request at a time to a slow model, never blocking the caller (no ROS).

A camera gives 15-30 frames per second and a served detector answers a few: the caller
:meth:`~RequestScheduler.submit`\\ s every frame and returns at once; one worker thread
sends them one at a time, so at most one request is in flight. A frame waiting while a
request runs is replaced by a newer one (counted as skipped): a detection is worth most for
the newest view. ``min_period`` spaces request starts (a rate limit for a paid or shared
endpoint). Each outcome, with the job it was computed on (so a result keeps its own
frame's stamp), goes to ``deliver`` on the worker thread; none is delivered once
:meth:`~RequestScheduler.close` has returned.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, TypeVar

Job = TypeVar("Job")
Result = TypeVar("Result")


@dataclass(frozen=True)
class FinishedJob(Generic[Job, Result]):
    """A finished request: its job, the result or the exception it raised, and how long
    it took (s)."""

    job: Job
    result: Result | None
    error: Exception | None
    seconds: float


@dataclass(frozen=True)
class SchedulerStats:
    """Counts so far: jobs submitted, replaced while waiting, sent, and failed."""

    submitted: int
    skipped: int
    sent: int
    failed: int


class RequestScheduler(Generic[Job, Result]):
    """Runs ``work`` on the newest submitted job, one at a time, on its own thread."""

    def __init__(self, work: Callable[[Job], Result],
                 deliver: Callable[[FinishedJob[Job, Result]], None], min_period: float = 0.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if not (math.isfinite(min_period) and min_period >= 0.0):
            raise ValueError(f"min_period {min_period!r} must be a finite number >= 0")
        self._work = work
        self._deliver = deliver
        self._min_period = min_period
        self._clock = clock
        self._cond = threading.Condition()
        self._pending: list[Job] = []  # the waiting job, if any
        self._busy = False
        self._closed = False
        self._last_start = -math.inf
        self._submitted = self._skipped = self._sent = self._failed = 0
        self._thread = threading.Thread(target=self._run, name="detector-requests",
                                        daemon=True)
        self._thread.start()

    def submit(self, job: Job) -> bool:
        """Queue ``job`` for the next request; True when it replaced a waiting one (that
        one is skipped). Ignored once closed."""
        with self._cond:
            if self._closed:
                return False
            replaced = bool(self._pending)
            self._skipped += int(replaced)
            self._submitted += 1
            self._pending = [job]
            self._cond.notify_all()
            return replaced

    def set_min_period(self, min_period: float) -> None:
        """A new rate limit, from the next request start (ValueError below 0)."""
        if not (math.isfinite(min_period) and min_period >= 0.0):
            raise ValueError(f"min_period {min_period!r} must be a finite number >= 0")
        with self._cond:
            self._min_period = min_period
            self._cond.notify_all()

    @property
    def in_flight(self) -> bool:
        """Whether a request is running now."""
        with self._cond:
            return self._busy

    def stats(self) -> SchedulerStats:
        """The counts so far."""
        with self._cond:
            return SchedulerStats(self._submitted, self._skipped, self._sent, self._failed)

    def close(self, timeout: float = 1.0) -> bool:
        """Stop: the waiting job is dropped, a running request's outcome is not delivered.
        Waits up to ``timeout`` s for the worker; True when it has ended (a request hung
        in the network ends with its own timeout, on a daemon thread)."""
        with self._cond:
            self._closed = True
            self._pending = []
            self._cond.notify_all()
        self._thread.join(timeout)
        return not self._thread.is_alive()

    def _next_job(self) -> list[Job]:
        """Wait for a job whose start the rate limit allows: [job], or [] once closed."""
        with self._cond:
            while not self._closed:
                if not self._pending:
                    self._cond.wait()
                    continue
                wait = self._last_start + self._min_period - self._clock()
                if wait <= 0.0:
                    taken, self._pending = self._pending, []
                    self._busy = True
                    self._sent += 1
                    self._last_start = self._clock()
                    return taken
                self._cond.wait(wait)
            return []

    def _run(self) -> None:
        while True:
            taken = self._next_job()
            if not taken:
                return
            job = taken[0]
            started = self._clock()
            result: Result | None = None
            error: Exception | None = None
            try:
                result = self._work(job)
            except Exception as err:  # delivered to the caller, who counts and logs it
                error = err
            outcome = FinishedJob(job, result, error, self._clock() - started)
            with self._cond:
                self._busy = False
                self._failed += int(error is not None)
                if self._closed:
                    return
                # Under the lock, so close() returning means no delivery is under way.
                self._deliver(outcome)
