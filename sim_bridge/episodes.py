"""ObjectNav episodes on generated worlds and the paper's lifelong grouping (no ROS).

Lifelong protocol (paper, Sec. IV-A "Lifelong ObjectNav Dataset Generation"): episodes are
grouped by scene, then by floor, where start heights differing by less than 0.5 m are the
same floor. Inside a group the map and the memory carry over and the robot starts where the
previous episode ended; a new group starts from scratch with the episode's own start pose.
This module only builds the groups and says which episodes start fresh
(:func:`lifelong_schedule`); the benchmark runner applies the carry-over, and for a
continued episode it recomputes l from the actual start with
:func:`sim_bridge.ground_truth.shortest_path_length`.
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sim_bridge.ground_truth import floor_ground_truth
from sim_bridge.world import World
from sim_bridge.world_generator import generate_world

GENERATOR_VERSION = "oval-objectnav-1"
DATASET_FORMAT = "oval_objectnav_dataset"
SAME_FLOOR_HEIGHT = 0.5  # m; the paper's same-floor height difference
# Larger dataset files are refused unread (a 10 000-episode dataset is about 4 MB).
MAX_DATASET_BYTES = 64 << 20


@dataclass(frozen=True)
class Episode:
    """One ObjectNav task: start pose on a floor of a scene and a goal category."""

    episode_id: str
    scene: str  # World.name
    world_seed: int
    floor: int
    floor_z: float
    start_xyz: tuple[float, float, float]
    start_yaw: float
    goal_category: str
    shortest_path_length: float  # l of SPL from the start pose, metres

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready dict."""
        return {
            "episode_id": self.episode_id,
            "scene": self.scene,
            "world_seed": self.world_seed,
            "floor": self.floor,
            "floor_z": self.floor_z,
            "start_xyz": list(self.start_xyz),
            "start_yaw": self.start_yaw,
            "goal_category": self.goal_category,
            "shortest_path_length": self.shortest_path_length,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Episode:
        """Inverse of :meth:`to_dict`."""
        x, y, z = (float(v) for v in d["start_xyz"])
        return cls(
            str(d["episode_id"]),
            str(d["scene"]),
            int(d["world_seed"]),
            int(d["floor"]),
            float(d["floor_z"]),
            (x, y, z),
            float(d["start_yaw"]),
            str(d["goal_category"]),
            float(d["shortest_path_length"]),
        )


@dataclass(frozen=True)
class Group:
    """Episodes of one scene and floor, run in order with map and memory carried over."""

    scene: str
    floor_z: float  # start height of the group's first episode
    episodes: tuple[Episode, ...]


@dataclass(frozen=True)
class EpisodeConfig:
    """Constants of :func:`generate_objectnav_episodes`."""

    min_shortest_path: float = 1.0  # m; a start must not already be (nearly) at the goal
    tries_per_episode: int = 500  # random start draws before giving up on a world


def generate_objectnav_episodes(
    world: World, count: int, seed: int, config: EpisodeConfig | None = None
) -> list[Episode]:
    """``count`` episodes with start cells drawn uniformly from the free space of a random
    floor, a goal category present on that floor, and l finite and >= min_shortest_path."""
    cfg = config or EpisodeConfig()
    rng = np.random.default_rng(seed)
    floors = []
    for fl in sorted(world.floors, key=lambda f: f.index):
        gt = floor_ground_truth(world, fl.index)
        cats = sorted({o.category for o in world.objects if o.floor == fl.index})
        # A goal is reachable iff it has a free success cell (its distance there is 0):
        # the mask, not the distance field, so only the drawn goals' fields are computed.
        reachable = [c for c in cats if gt.success_mask(c).any()]
        cells = np.argwhere(gt.grid.free)
        if reachable and len(cells):
            floors.append((fl, gt, reachable, cells))
    if not floors:
        raise ValueError(f"world {world.name!r} has no floor with a reachable goal")
    episodes: list[Episode] = []
    tries = 0
    while len(episodes) < count:
        tries += 1
        if tries > cfg.tries_per_episode * max(1, count):
            raise RuntimeError(f"could not place {count} episodes in world {world.name!r}")
        fl, gt, cats, cells = floors[int(rng.integers(len(floors)))]
        category = cats[int(rng.integers(len(cats)))]
        row, col = (int(v) for v in cells[int(rng.integers(len(cells)))])
        yaw = float(rng.uniform(-math.pi, math.pi))
        length = float(gt.distance_to_goal(category)[row, col])
        if not math.isfinite(length) or length < cfg.min_shortest_path:
            continue
        x, y = gt.grid.cell_to_world(row, col)
        episodes.append(
            Episode(
                f"{world.name}_{len(episodes):04d}",
                world.name,
                world.seed,
                fl.index,
                fl.z,
                (x, y, fl.z),
                yaw,
                category,
                length,
            )
        )
    return episodes


def make_lifelong_groups(
    episodes: Sequence[Episode], same_floor_height: float = SAME_FLOOR_HEIGHT
) -> list[Group]:
    """The paper's grouping: by scene (in order of first appearance), then by floor height.

    An episode joins the first group of its scene whose first episode's start height differs
    from its own by less than ``same_floor_height``; otherwise it opens a new group. Heights
    come from ``start_xyz``, not from the floor index. Order inside a group is the input
    order.
    """
    buckets: dict[str, list[tuple[float, list[Episode]]]] = {}
    for ep in episodes:
        z = ep.start_xyz[2]
        floors = buckets.setdefault(ep.scene, [])
        for ref_z, members in floors:
            if abs(z - ref_z) < same_floor_height:
                members.append(ep)
                break
        else:
            floors.append((z, [ep]))
    return [
        Group(scene, ref_z, tuple(members))
        for scene, floors in buckets.items()
        for ref_z, members in floors
    ]


def lifelong_schedule(groups: Sequence[Group]) -> list[tuple[Episode, bool]]:
    """Episodes in run order, each with ``starts_fresh``: True for the first of a group
    (clear map and memory, use its start pose); False means continue from the previous
    episode's end pose with map and memory kept."""
    return [(ep, i == 0) for g in groups for i, ep in enumerate(g.episodes)]


@dataclass(frozen=True)
class WorldRef:
    """Which world a dataset was built on; the hash detects a changed generator."""

    name: str
    seed: int
    content_hash: str


@dataclass(frozen=True)
class Dataset:
    """Lifelong ObjectNav dataset: groups of episodes plus how they were made."""

    seed: int
    generator_version: str
    worlds: tuple[WorldRef, ...]
    groups: tuple[Group, ...]

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready dict."""
        return {
            "format": DATASET_FORMAT,
            "generator_version": self.generator_version,
            "seed": self.seed,
            "worlds": [
                {"name": w.name, "seed": w.seed, "content_hash": w.content_hash}
                for w in self.worlds
            ],
            "groups": [
                {
                    "scene": g.scene,
                    "floor_z": g.floor_z,
                    "episodes": [e.to_dict() for e in g.episodes],
                }
                for g in self.groups
            ],
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Dataset:
        """Inverse of :meth:`to_dict`; anything else raises ValueError saying what."""
        if not isinstance(d, dict) or d.get("format") != DATASET_FORMAT:
            raise ValueError(f"not an {DATASET_FORMAT} file")
        try:
            return cls._from_dict(d)
        except (KeyError, TypeError, ValueError, AttributeError, OverflowError) as err:
            # Hand-edited or foreign files: a missing key, a list where a number belongs...
            raise ValueError(f"malformed {DATASET_FORMAT} file ({type(err).__name__}: "
                             f"{str(err)[:200]})") from None

    @classmethod
    def _from_dict(cls, d: dict[str, Any]) -> Dataset:
        return cls(
            int(d["seed"]),
            str(d["generator_version"]),
            tuple(
                WorldRef(str(w["name"]), int(w["seed"]), str(w["content_hash"]))
                for w in d["worlds"]
            ),
            tuple(
                Group(
                    str(g["scene"]),
                    float(g["floor_z"]),
                    tuple(Episode.from_dict(e) for e in g["episodes"]),
                )
                for g in d["groups"]
            ),
        )


def draw_world_seeds(rng: np.random.Generator, count: int) -> list[int]:
    """``count`` distinct world seeds drawn from ``rng`` (every dataset builder uses this)."""
    return [int(s) for s in rng.choice(1_000_000, size=count, replace=False)]


def generate_dataset(
    seed: int, worlds: int, episodes_per_world: int, config: EpisodeConfig | None = None
) -> Dataset:
    """Worlds from :func:`generate_world` with seeds drawn from ``seed``, their episodes,
    and the lifelong groups (world after world, so groups never mix scenes)."""
    rng = np.random.default_rng(seed)
    world_seeds = draw_world_seeds(rng, worlds)
    refs: list[WorldRef] = []
    episodes: list[Episode] = []
    for ws in world_seeds:
        world = generate_world(ws)
        refs.append(WorldRef(world.name, ws, world.content_hash()))
        episodes += generate_objectnav_episodes(
            world, episodes_per_world, int(rng.integers(2**31)), config
        )
    return Dataset(seed, GENERATOR_VERSION, tuple(refs), tuple(make_lifelong_groups(episodes)))


def load_world(ref: WorldRef, generate: Callable[[int], World] = generate_world) -> World:
    """Regenerate a dataset's world (with ``generate``, e.g. a cache); raises ValueError if
    the generator no longer makes the same one."""
    world = generate(ref.seed)
    if world.name != ref.name or world.content_hash() != ref.content_hash:
        raise ValueError(f"world {ref.name!r} (seed {ref.seed}) differs from the dataset's")
    return world


def save_dataset(dataset: Dataset, path: str | Path) -> None:
    """Write a dataset as JSON."""
    Path(path).write_text(json.dumps(dataset.to_dict(), indent=1) + "\n", encoding="utf-8")


def load_dataset(path: str | Path) -> Dataset:
    """Read a dataset written by :func:`save_dataset`. A file that is too big, not UTF-8
    JSON or not a dataset raises ValueError; one that cannot be read, OSError."""
    path = Path(path)
    size = path.stat().st_size
    if size > MAX_DATASET_BYTES:
        raise ValueError(f"dataset file of {size} bytes exceeds {MAX_DATASET_BYTES}")
    try:
        raw = json.loads(path.read_text(encoding="utf-8"))
    except RecursionError:  # nesting deeper than the parser's stack
        raise ValueError("dataset file nests too deeply to be a dataset") from None
    return Dataset.from_dict(raw)


def main(argv: Sequence[str] | None = None) -> None:
    """CLI: ``python -m sim_bridge.episodes --seed 0 --worlds 4 --episodes 25 --out d.json``."""
    parser = argparse.ArgumentParser(description="Generate a lifelong ObjectNav dataset.")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--worlds", type=int, default=4)
    parser.add_argument("--episodes", type=int, default=25, help="episodes per world")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    dataset = generate_dataset(args.seed, args.worlds, args.episodes)
    save_dataset(dataset, args.out)
    count = sum(len(g.episodes) for g in dataset.groups)
    print(f"{count} episodes in {len(dataset.groups)} groups -> {args.out}")


if __name__ == "__main__":
    main()
