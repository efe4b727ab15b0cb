"""Unit: the detector's request scheduler with a fake backend (no ROS, no network)."""

from __future__ import annotations

import itertools
import threading
import time

import pytest
from conftest import wait_until

from oval_ros.perception.scheduler import FinishedJob, RequestScheduler


def pause() -> None:
    time.sleep(0.002)


class FakeBackend:
    """Blocks each request until released; records how many run at once."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.started: list[int] = []
        self.running = 0
        self.most_running = 0
        self.release = threading.Semaphore(0)

    def __call__(self, job: int) -> str:
        with self.lock:
            self.started.append(job)
            self.running += 1
            self.most_running = max(self.most_running, self.running)
        self.release.acquire()
        with self.lock:
            self.running -= 1
        if job < 0:
            raise RuntimeError(f"job {job} failed")
        return f"result {job}"


def test_newest_replaces_waiting_one_at_a_time_in_order() -> None:
    backend = FakeBackend()
    delivered: list[FinishedJob[int, str]] = []
    scheduler = RequestScheduler(backend, delivered.append)
    try:
        assert scheduler.submit(1) is False
        assert wait_until(lambda: backend.started == [1], 5, pause)
        assert scheduler.in_flight
        # While 1 runs, 2 and 3 wait in turn: 3 replaces 2, which is never sent.
        assert scheduler.submit(2) is False
        assert scheduler.submit(3) is True
        t0 = time.monotonic()
        assert scheduler.submit(4) is True  # the caller never blocks on the backend
        assert time.monotonic() - t0 < 0.1
        backend.release.release()
        assert wait_until(lambda: backend.started == [1, 4], 5, pause)
        backend.release.release()
        assert wait_until(lambda: len(delivered) == 2, 5, pause)
        assert [(o.job, o.result, o.error) for o in delivered] == [
            (1, "result 1", None), (4, "result 4", None)]
        assert backend.most_running == 1
        stats = scheduler.stats()
        assert (stats.submitted, stats.skipped, stats.sent, stats.failed) == (4, 2, 2, 0)
        assert not scheduler.in_flight
    finally:
        assert scheduler.close()


def test_failure_is_delivered_and_the_next_job_runs() -> None:
    backend = FakeBackend()
    delivered: list[FinishedJob[int, str]] = []
    scheduler = RequestScheduler(backend, delivered.append)
    try:
        scheduler.submit(-1)
        backend.release.release()
        assert wait_until(lambda: len(delivered) == 1, 5, pause)
        assert isinstance(delivered[0].error, RuntimeError) and delivered[0].result is None
        scheduler.submit(5)
        backend.release.release()
        assert wait_until(lambda: len(delivered) == 2, 5, pause)
        assert delivered[1].result == "result 5" and scheduler.stats().failed == 1
    finally:
        scheduler.close()


def test_min_period_spaces_request_starts() -> None:
    starts: list[float] = []

    def work(job: int) -> int:
        starts.append(time.monotonic())
        return job

    delivered: list[FinishedJob[int, int]] = []
    scheduler = RequestScheduler(work, delivered.append, min_period=0.2)
    try:
        def feed() -> None:
            scheduler.submit(len(starts))
            time.sleep(0.01)

        assert wait_until(lambda: len(delivered) >= 3, 5, feed)
        gaps = [b - a for a, b in itertools.pairwise(starts)]
        assert min(gaps) >= 0.2 - 1e-3 and scheduler.stats().skipped > 0
    finally:
        scheduler.close()


def test_nothing_delivered_after_close() -> None:
    backend = FakeBackend()
    delivered: list[FinishedJob[int, str]] = []
    scheduler = RequestScheduler(backend, delivered.append)
    scheduler.submit(1)
    assert wait_until(lambda: backend.started == [1], 5, pause)
    assert scheduler.close(timeout=0.05) is False  # the request is still running
    assert scheduler.submit(2) is False
    backend.release.release()
    assert wait_until(lambda: not scheduler.in_flight, 5, pause)
    assert scheduler.close()
    assert delivered == [] and backend.started == [1]


def test_bad_min_period_refused() -> None:
    with pytest.raises(ValueError):
        RequestScheduler(lambda j: j, lambda o: None, min_period=float("nan"))
