"""Runs every (method, setting, group) task, serially or on worker processes.

A worker takes whole groups (lifelong state never crosses processes) and every random
stream comes from (seed, group, episode), never from which worker ran what, so a parallel
run gives the same records as a serial one; records are sorted by (setting, method,
episode id) before they are returned.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Sequence
from typing import TypeVar

from oval_ros.benchmark.episode import SETTINGS, GroupTask, RunSettings, run_group_task
from oval_ros.benchmark.methods import METHODS
from oval_ros.benchmark.pictures import PictureRequest
from oval_ros.benchmark.progress import Progress
from oval_ros.benchmark.records import EpisodeRecord
from sim_bridge.episodes import Dataset

T = TypeVar("T")
TaskFunction = Callable[[GroupTask], list[T]]


def make_tasks(dataset: Dataset, methods: Sequence[str], settings: Sequence[str],
               run: RunSettings, pictures: PictureRequest | None = None) -> list[GroupTask]:
    """One task per (setting, method, group), in that nesting order; ``pictures`` asks
    for top-down pictures of failed episodes (they do not change any result)."""
    for name in methods:
        if name not in METHODS:
            raise ValueError(f"unknown method {name!r}; known: {', '.join(METHODS)}")
    for setting in settings:
        if setting not in SETTINGS:
            raise ValueError(f"unknown setting {setting!r}; known: {', '.join(SETTINGS)}")
    refs = {w.name: w for w in dataset.worlds}
    return [
        GroupTask(name, setting, gi, group, refs[group.scene], run, pictures)
        for setting in settings
        for name in methods
        for gi, group in enumerate(dataset.groups)
    ]


def record_key(record: EpisodeRecord) -> tuple[str, str, str]:
    """The order of a report: setting, method, episode id."""
    return (record.setting, record.method, record.episode_id)


def _indexed(job: tuple[TaskFunction[T], int, GroupTask]) -> tuple[int, list[T]]:
    """Worker side: run one task and say which it was."""
    function, index, task = job
    return index, function(task)


def execute(tasks: Sequence[GroupTask], workers: int,
            function: TaskFunction[T] = run_group_task,  # type: ignore[assignment]
            progress: Progress | None = None) -> list[T]:
    """All tasks' results, concatenated in task order whatever the worker count.

    ``workers`` <= 1 runs in this process; otherwise a 'spawn' pool (a fresh interpreter
    per worker: no pybullet client is ever shared through fork) takes one task at a time,
    longest first.
    """
    order = sorted(range(len(tasks)), key=lambda i: -tasks[i].episodes)
    results: dict[int, list[T]] = {}
    if workers <= 1:
        for i in order:
            results[i] = function(tasks[i])
            if progress is not None:
                progress.advance(tasks[i].episodes)
    else:
        ctx = multiprocessing.get_context("spawn")
        jobs = [(function, i, tasks[i]) for i in order]
        with ctx.Pool(processes=workers) as pool:
            for i, out in pool.imap_unordered(_indexed, jobs):
                results[i] = out
                if progress is not None:
                    progress.advance(tasks[i].episodes)
    return [item for i in range(len(tasks)) for item in results[i]]


def run_benchmark(tasks: Sequence[GroupTask], workers: int, progress: Progress | None = None
                  ) -> list[EpisodeRecord]:
    """Every task's episode records, sorted by :func:`record_key`."""
    return sorted(execute(tasks, workers, run_group_task, progress), key=record_key)
