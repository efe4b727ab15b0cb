"""Benchmark datasets: generated worlds cut into lifelong groups of equal length.

:func:`build_dataset` draws world seeds like :func:`sim_bridge.episodes.generate_dataset`,
generates a pool of episodes per world, optionally keeps only some goal categories, groups
them with the paper's rule (:func:`sim_bridge.episodes.make_lifelong_groups`) and keeps
the first ``episodes_per_group`` of each group; :func:`trim_dataset` does the last step
for a dataset file.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from sim_bridge.episodes import (
    GENERATOR_VERSION,
    Dataset,
    Group,
    WorldRef,
    draw_world_seeds,
    generate_objectnav_episodes,
    make_lifelong_groups,
)
from sim_bridge.world_generator import generate_world


@dataclass(frozen=True)
class DatasetConfig:
    """Pool sizes: episodes drawn per (floor x wanted episode), without and with a goal
    filter (a filter throws most draws away)."""

    pool_factor: int = 2
    filtered_pool_factor: int = 12


def build_dataset(
    seed: int,
    worlds: int,
    episodes_per_group: int,
    goals: Sequence[str] | None = None,
    config: DatasetConfig | None = None,
) -> Dataset:
    """A dataset of ``worlds`` generated worlds, groups of up to ``episodes_per_group``."""
    if worlds < 1 or episodes_per_group < 1:
        raise ValueError("need at least one world and one episode per group")
    cfg = config or DatasetConfig()
    wanted = frozenset(goals) if goals else None
    rng = np.random.default_rng(seed)
    world_seeds = draw_world_seeds(rng, worlds)
    refs: list[WorldRef] = []
    groups: list[Group] = []
    for ws in world_seeds:
        world = generate_world(ws)
        refs.append(WorldRef(world.name, ws, world.content_hash()))
        factor = cfg.pool_factor if wanted is None else cfg.filtered_pool_factor
        count = episodes_per_group * len(world.floors) * factor
        pool = generate_objectnav_episodes(world, count, int(rng.integers(2**31)))
        if wanted is not None:
            pool = [e for e in pool if e.goal_category in wanted]
        groups += [replace(g, episodes=g.episodes[:episodes_per_group])
                   for g in make_lifelong_groups(pool)]
    if not groups:
        raise ValueError(f"no episode with a goal among {sorted(wanted or ())}")
    return Dataset(seed, GENERATOR_VERSION, tuple(refs), tuple(groups))


def trim_dataset(dataset: Dataset, episodes_per_group: int | None) -> Dataset:
    """A dataset with every group cut to its first ``episodes_per_group`` (None: as is)."""
    if episodes_per_group is None:
        return dataset
    groups = tuple(replace(g, episodes=g.episodes[:episodes_per_group])
                   for g in dataset.groups)
    return replace(dataset, groups=groups)


def read_goal_file(path: str | Path) -> list[str]:
    """Goal categories, one per line; blank lines and '#' comments are skipped."""
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    return [s for s in (line.split("#", 1)[0].strip() for line in lines) if s]
