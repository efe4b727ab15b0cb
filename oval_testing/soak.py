"""A long lifelong run on the mission's graph (issue 27's soak): groups of goals in worlds
taken in turn, every node's resident memory and the memory database's size sampled.

The graph and its client are :func:`oval_testing.chaos.mission_session`'s. A group is a
world (``world_seeds`` in turn, floor 0) reset into with ``start_group`` (map and memory
emptied, the simulator loads the world) and ``goals_per_group`` goals drawn (seeded) from
the floor's categories, each starting where the last ended. Samples are taken every
``period`` seconds by a thread that reads only ``/proc`` and the database file, and at
every reset (the simulator's RSS right after it, to see growth per reset).

What it reports: for every node its RSS at the first sample at or after ``warmup`` seconds
and at the end, and the ratio (:func:`growth`); the simulator's mean RSS after the resets of
the last cycle through the worlds against the first cycle that began after the warm-up
(:func:`reset_growth`: its cache of worlds fills during the first cycles, then a leak per
reset would show as a rise from cycle to cycle).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from oval_testing.chaos import lifelong_goals, mission_session
from sim_bridge.labeller import evaluation_category_of
from sim_bridge.world_generator import generate_world


def rss_kib(pid: int) -> int | None:
    """A process's resident set size (KiB) from /proc (None: gone or unreadable)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text(encoding="ascii").splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except (OSError, ValueError):
        return None
    return None


@dataclass(frozen=True)
class Sample:
    """One look at the graph: seconds since the start, RSS per node (KiB), database bytes,
    goals finished."""

    t: float
    rss: dict[str, int]
    db_bytes: int
    goals: int


@dataclass
class SoakResult:
    """The run: samples, the simulator's RSS after each reset (seconds since the start, world
    seed, KiB), goals and successes, and the error that ended it early ('' = none)."""

    samples: list[Sample] = field(default_factory=list)
    resets: list[tuple[float, int, int]] = field(default_factory=list)
    goals: int = 0
    successes: int = 0
    error: str = ""


def _db_bytes(db: Path) -> int:
    """The database with its write-ahead log and shared-memory files."""
    return sum(p.stat().st_size for p in (db, Path(f"{db}-wal"), Path(f"{db}-shm"))
               if p.exists())


def growth(result: SoakResult, warmup: float) -> dict[str, tuple[int, int, float]]:
    """Per node: (RSS at the first sample at or after ``warmup`` s, RSS at the last
    sample, last / first); nodes missing from either sample are left out."""
    later = [s for s in result.samples if s.t >= warmup]
    if len(later) < 2:
        return {}
    first, last = later[0], later[-1]
    return {n: (first.rss[n], last.rss[n], last.rss[n] / first.rss[n])
            for n in first.rss if n in last.rss and first.rss[n] > 0}


def reset_growth(result: SoakResult, worlds: int, warmup: float) -> float | None:
    """The simulator's mean RSS after the last ``worlds`` resets over the mean after the
    first ``worlds`` resets that began at or after ``warmup`` s (None: fewer than two
    cycles after the warm-up)."""
    later = [rss for t, _, rss in result.resets if t >= warmup]
    if len(later) < 2 * worlds:
        return None
    return (sum(later[-worlds:]) / worlds) / (sum(later[:worlds]) / worlds)


def run_soak(work: Path, duration: float, seed: int, domain_id: int,
             world_seeds: tuple[int, ...] = (4, 5, 6), goals_per_group: int = 10,
             period: float = 30.0, resolution: str = "320x240", max_steps: int = 500,
             goal_timeout: float = 900.0, say: Callable[[str], None] = print) -> SoakResult:
    """Goals until ``duration`` seconds have passed (the goal in flight then finishes)."""
    from oval_ros.mission.client import GoalRecord, MissionError

    result = SoakResult()
    start = time.monotonic()
    stop = threading.Event()
    try:
        with mission_session(work, seed, domain_id, world_seeds[0], 0, resolution,
                             max_steps) as (graph, client, memory):
            db = Path(str(memory["db_path"]))

            def sample() -> None:
                rss = {n: r for n, p in graph.procs.items() if (r := rss_kib(p.pid))}
                result.samples.append(Sample(time.monotonic() - start, rss, _db_bytes(db),
                                             result.goals))

            def sampler() -> None:
                while not stop.wait(period):
                    sample()

            sample()
            thread = threading.Thread(target=sampler, daemon=True)
            thread.start()
            group = 0
            while time.monotonic() - start < duration:
                world_seed = world_seeds[group % len(world_seeds)]
                world = generate_world(world_seed)
                goals = lifelong_goals([o.category for o in world.objects if o.floor == 0],
                                       goals_per_group, seed + group)
                client.start_group(world_seed, 0, 180.0)
                result.resets.append((time.monotonic() - start, world_seed,
                                      rss_kib(graph.procs["sim_bridge"].pid) or 0))
                for i, goal in enumerate(goals):
                    if i:
                        client.continue_group(180.0)
                    record = GoalRecord(i, goal, evaluation_category_of(goal))
                    client.run_goal(record, f"soak{group}-world{world_seed}", goal_timeout)
                    result.goals += 1
                    result.successes += int(record.success)
                    say(f"{time.monotonic() - start:7.0f} s group {group} goal {i + 1} "
                        f"{goal!r}: success={record.success} steps={record.steps}")
                    if time.monotonic() - start >= duration:
                        break
                group += 1
            stop.set()  # no sample while the graph stops
            thread.join()
            sample()
    except MissionError as err:
        result.error = str(err)
    finally:
        stop.set()
    return result
