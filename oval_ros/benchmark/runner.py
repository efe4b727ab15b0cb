"""Runs every (method, setting, group) task, serially, on worker processes or on Ray.

A worker takes whole groups (lifelong state never crosses processes) and every random
stream comes from (seed, group, episode), never from which worker ran what, so a parallel
or distributed run gives the same records as a serial one; records are sorted by (setting,
method, episode id) before they are returned.

Executors: ``local`` (the default) is a 'spawn' process pool on this machine; ``ray`` sends
the same tasks to a Ray cluster (``ray_address``: "auto" or "ray://host:10001" for a running
cluster; None starts a private local instance with ``workers`` CPUs). A task carries all it
needs: the world is regenerated from its seed (and checked against its content hash), and
failure pictures come back as PNG bytes that this process writes, so workers on other
machines share no disk with it.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeVar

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


EXECUTORS: tuple[str, ...] = ("local", "ray")


def _run_detached(task: GroupTask) -> tuple[list[EpisodeRecord], dict[str, bytes]]:
    """Ray worker side: run one task with its pictures drawn into a private folder and
    returned as bytes (the worker may share no disk with the caller)."""
    if task.pictures is None:
        return run_group_task(task), {}
    with tempfile.TemporaryDirectory(prefix="oval_pictures_") as folder:
        local = dataclasses.replace(task, pictures=dataclasses.replace(task.pictures,
                                                                       directory=folder))
        records = run_group_task(local)
        return records, {p.name: p.read_bytes() for p in Path(folder).glob("*.png")}


def ray_runtime_env() -> dict[str, Any]:
    """Worker environment of a Ray run: this checkout's source first on PYTHONPATH when it
    exists there (same machine); elsewhere the workers' installed oval_ros is used."""
    root = str(Path(__file__).resolve().parents[2])
    path = os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH", "")) if p)
    return {"env_vars": {"PYTHONPATH": path}}


def execute_ray(tasks: Sequence[GroupTask], workers: int, address: str | None = None,
                progress: Progress | None = None) -> list[EpisodeRecord]:
    """All tasks' records on Ray, in task order (see the module docstring)."""
    import ray  # optional at import time: only this executor needs it

    started_here = not ray.is_initialized()
    if started_here:
        if address is None:
            # A private instance on the loopback only (nothing leaves this machine).
            ray.init(num_cpus=max(1, workers), include_dashboard=False, log_to_driver=False,
                     runtime_env=ray_runtime_env(), _node_ip_address="127.0.0.1")
        else:
            ray.init(address=address, log_to_driver=False, runtime_env=ray_runtime_env())
    try:
        remote = ray.remote(num_cpus=1)(_run_detached)
        order = sorted(range(len(tasks)), key=lambda i: -tasks[i].episodes)
        pending = {remote.remote(tasks[i]): i for i in order}
        results: dict[int, list[EpisodeRecord]] = {}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                i = pending.pop(ref)
                records, pictures = ray.get(ref)
                results[i] = records
                request = tasks[i].pictures
                for name, data in pictures.items():
                    if request is not None:
                        (Path(request.directory) / name).write_bytes(data)
                if progress is not None:
                    progress.advance(tasks[i].episodes)
    finally:
        if started_here:
            ray.shutdown()
    return [r for i in range(len(tasks)) for r in results[i]]


def run_benchmark(tasks: Sequence[GroupTask], workers: int, progress: Progress | None = None,
                  executor: str = "local", ray_address: str | None = None
                  ) -> list[EpisodeRecord]:
    """Every task's episode records, sorted by :func:`record_key`."""
    if executor == "ray":
        records = execute_ray(tasks, workers, ray_address, progress)
    elif executor == "local":
        records = execute(tasks, workers, run_group_task, progress)
    else:
        raise ValueError(f"unknown executor {executor!r}; known: {', '.join(EXECUTORS)}")
    return sorted(records, key=record_key)
