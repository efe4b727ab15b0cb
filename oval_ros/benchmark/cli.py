"""``oval_benchmark``: run the lifelong / standard ObjectNav benchmark and write the report.

Presets (every option given explicitly overrides the preset's value):

- ``quick``: 2 worlds, groups of 3, oval / vlfm-like / goat-like, lifelong only,
  160x120, 300 steps: a few minutes on 2 cores.
- ``full``: 8 worlds, groups of 10 (a whole floor per group, where the memory should
  pay), every method in the lifelong setting and the Table I / Table IV methods in the
  standard setting, 160x120, 500 steps.
- ``memory``: the ``full`` dataset, lifelong only, for the memory's payoff: oval,
  paper-memory (the paper's same-label association), vlfm-like and no-memory, compared
  paired on the same episodes.
- ``paper``: 24 worlds in groups of 10; the lifelong main comparisons (oval, vlfm-like,
  no-memory, no-verification, no-sighting-gate) on every group (>= 300 episodes), the
  other lifelong methods on the first 15 groups (150 episodes) and the standard setting of
  Table I/III (oval, vlfm-like, goat-like) on the first 10 (100); ``--methods`` lifts the
  limits.

160x120 instead of the simulator's 320x240 default: rendering is ~60 % of a step and
2.6x cheaper at that size, and the labeller's size-dependent misses scale with the image.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from oval_ros.benchmark.dataset import build_dataset, read_goal_file, trim_dataset
from oval_ros.benchmark.episode import LIFELONG, SETTINGS, STANDARD, GroupTask, RunSettings
from oval_ros.benchmark.methods import METHODS
from oval_ros.benchmark.pictures import FAILURES_DIR, PictureRequest
from oval_ros.benchmark.progress import Progress
from oval_ros.benchmark.report import RunInfo, machine_description, write_outputs
from oval_ros.benchmark.runner import EXECUTORS, make_tasks, run_benchmark
from oval_ros.goals.synonyms import WordNetLayer
from oval_ros.goals.wordings import DEFAULT_WORDINGS
from sim_bridge.episodes import Dataset, load_dataset

TABLE_METHODS = ("oval", "vlfm-like", "goat-like", "no-footprint", "no-distance",
                 "no-semantic")


@dataclass(frozen=True)
class Preset:
    """Defaults of one preset; ``methods`` per setting; ``group_limits``: setting -> method
    -> how many of the dataset's groups (the first ones) that method runs (default all),
    so cheap comparisons get more episodes than the rest."""

    worlds: int
    episodes_per_group: int
    max_steps: int
    width: int
    height: int
    methods: dict[str, tuple[str, ...]] = field(default_factory=dict)
    group_limits: dict[str, dict[str, int]] = field(default_factory=dict)


PAPER_LIFELONG_MAIN = ("oval", "vlfm-like", "no-memory", "no-verification",
                       "no-sighting-gate")
PAPER_LIFELONG_OTHERS = ("goat-like", "paper-memory", "nearest-frontier", "no-distance",
                         "no-semantic", "no-footprint")


PRESETS: dict[str, Preset] = {
    "quick": Preset(2, 3, 300, 160, 120, {LIFELONG: ("oval", "vlfm-like", "goat-like")}),
    "full": Preset(8, 10, 500, 160, 120, {LIFELONG: tuple(METHODS), STANDARD: TABLE_METHODS}),
    "memory": Preset(8, 10, 500, 160, 120, {
        LIFELONG: ("oval", "paper-memory", "vlfm-like", "no-memory")}),
    # 24 worlds give 34 whole-floor groups of 10; the first 30 (300 lifelong episodes) for
    # the main comparisons, 15 (150) for the other ablations, 10 (100) for Table I/III's
    # standard setting: about 85 min on 2 cores.
    "paper": Preset(24, 10, 500, 160, 120, {
        LIFELONG: PAPER_LIFELONG_MAIN + PAPER_LIFELONG_OTHERS,
        STANDARD: ("oval", "vlfm-like", "goat-like")},
        {LIFELONG: {**dict.fromkeys(PAPER_LIFELONG_MAIN, 30),
                    **dict.fromkeys(PAPER_LIFELONG_OTHERS, 15)},
         STANDARD: dict.fromkeys(("oval", "vlfm-like", "goat-like"), 10)}),
}


def _resolution(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"resolution must be WxH, not {text!r}") from None
    return w, h


def _names(text: str) -> list[str]:
    return [s.strip() for s in text.split(",") if s.strip()]


def build_parser() -> argparse.ArgumentParser:
    """The command line (see the module docstring for the presets)."""
    p = argparse.ArgumentParser(
        prog="oval_benchmark",
        description="Lifelong / standard ObjectNav benchmark of OVAL and its baselines and "
                    "ablations on the pybullet simulator; writes report.md, episodes.csv, "
                    "episodes.json and fig5_goal_index.png to --out.")
    p.add_argument("--preset", choices=sorted(PRESETS), default="quick")
    p.add_argument("--worlds", type=int, help="generated worlds (preset)")
    p.add_argument("--dataset", type=Path, help="a sim_bridge dataset JSON instead")
    p.add_argument("--seed", type=int, default=0, help="dataset and every random stream")
    p.add_argument("--episodes-per-group", type=int, help="goals per lifelong group")
    goals = p.add_mutually_exclusive_group()
    goals.add_argument("--goals", type=_names, help="comma list of goal categories to keep")
    goals.add_argument("--goal-file", type=Path, help="goal categories, one per line")
    p.add_argument("--vocabulary", type=Path, help="labeller vocabulary YAML")
    p.add_argument("--lexicon", type=Path, help="synonym lexicon YAML")
    p.add_argument("--goal-wordings", type=Path, nargs="?", const=DEFAULT_WORDINGS,
                   help="type each goal as a random wording of its category from this set "
                        "(default set when no path is given; same wording for every method)")
    p.add_argument("--no-wordnet", action="store_true",
                   help="leave WordNet out of goal resolution even where its data is "
                        "installed (by default it answers goals the lexicon does not know, "
                        "as in the memory node)")
    p.add_argument("--noise", type=float, default=1.0, help="labeller noise scale")
    p.add_argument("--resolution", type=_resolution, help="camera WxH (preset: 160x120)")
    p.add_argument("--max-steps", type=int, help="step budget per goal (preset)")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                   help="worker processes (default: one per core; with --executor ray and "
                        "no --ray-address: the private Ray instance's CPUs)")
    p.add_argument("--executor", choices=EXECUTORS, default="local",
                   help="local process pool (default) or a Ray cluster")
    p.add_argument("--ray-address", help="Ray cluster to join ('auto', or "
                   "'ray://HEAD:10001'); default: start a private local instance")
    p.add_argument("--methods", type=_names,
                   help=f"comma list of {', '.join(METHODS)} (preset)")
    p.add_argument("--setting", choices=(*SETTINGS, "both"),
                   help="lifelong, standard or both (preset)")
    p.add_argument("--out", type=Path, default=Path("benchmark_out"), help="output folder")
    p.add_argument("--failure-pictures", type=_names, default=["oval"],
                   help="comma list of methods whose failed episodes get a top-down PNG in "
                        f"<out>/{FAILURES_DIR}/ (default: oval; '' for none)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    return p


def select_tasks(dataset: Dataset, plan: dict[str, tuple[str, ...]], settings: RunSettings,
                 pictures: PictureRequest | None,
                 limits: dict[str, dict[str, int]]) -> list[GroupTask]:
    """The tasks of ``plan`` (setting -> methods), each method on the first
    ``limits[setting][method]`` groups (all where no limit is given)."""
    return [t for s, ms in plan.items()
            for t in make_tasks(dataset, ms, [s], settings, pictures)
            if t.group_index < limits.get(s, {}).get(t.method, len(dataset.groups))]


def main(argv: Sequence[str] | None = None) -> None:
    """Entry point of the ``oval_benchmark`` console script."""
    args = build_parser().parse_args(argv)
    preset = PRESETS[args.preset]
    worlds = args.worlds or preset.worlds
    per_group = args.episodes_per_group or preset.episodes_per_group
    width, height = args.resolution or (preset.width, preset.height)
    goals = args.goals or (read_goal_file(args.goal_file) if args.goal_file else None)
    if args.dataset is not None:
        dataset = trim_dataset(load_dataset(args.dataset), args.episodes_per_group)
        if goals:
            raise SystemExit("--goals/--goal-file filter generated datasets, not --dataset")
    else:
        dataset = build_dataset(args.seed, worlds, per_group, goals)
    settings = RunSettings(
        seed=args.seed, width=width, height=height,
        max_steps=args.max_steps or preset.max_steps, noise=args.noise,
        vocabulary=str(args.vocabulary) if args.vocabulary else None,
        lexicon=str(args.lexicon) if args.lexicon else None,
        goal_wordings=str(args.goal_wordings) if args.goal_wordings else None,
        wordnet=not args.no_wordnet and WordNetLayer().available())
    if args.setting is not None:
        chosen = SETTINGS if args.setting == "both" else (args.setting,)
        plan = {s: tuple(args.methods or preset.methods.get(s, TABLE_METHODS))
                for s in chosen}
    else:
        plan = {s: tuple(args.methods) if args.methods else ms
                for s, ms in preset.methods.items()}
    unknown = [m for m in args.failure_pictures if m not in METHODS]
    if unknown:
        raise SystemExit(f"--failure-pictures: unknown methods {unknown}")
    folder = args.out / FAILURES_DIR
    for old in folder.glob("*.png"):  # a previous run's pictures would mislead
        old.unlink()
    pictures = None
    if args.failure_pictures:
        folder.mkdir(parents=True, exist_ok=True)
        pictures = PictureRequest(str(folder), tuple(args.failure_pictures))
    tasks = select_tasks(dataset, plan, settings, pictures,
                         {} if args.methods else preset.group_limits)
    total = sum(t.episodes for t in tasks)
    progress = None if args.no_progress else Progress(total, "oval_benchmark ")
    t0 = time.monotonic()
    if args.ray_address and args.executor != "ray":
        raise SystemExit("--ray-address needs --executor ray")
    records = run_benchmark(tasks, args.workers, progress, args.executor, args.ray_address)
    if progress is not None:
        progress.close()
    info = RunInfo(
        command=shlex.join(["oval_benchmark", *(sys.argv[1:] if argv is None else argv)]),
        machine=machine_description(), wall_seconds=time.monotonic() - t0,
        workers=args.workers, settings=settings, worlds=len(dataset.worlds),
        groups=len(dataset.groups), episodes=sum(len(g.episodes) for g in dataset.groups),
        failure_pictures=pictures.methods if pictures else (), executor=args.executor)
    report = write_outputs(records, info, args.out)
    print(f"{len(records)} episodes -> {report}")


if __name__ == "__main__":
    main()
