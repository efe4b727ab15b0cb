"""Discrete vs continuous motion on the velocity-driven simulator base, side by side.

Runs ``oval_mission --rehearsal`` (the real robot's graph on the simulated ``cmd_vel`` base,
actions or paths driven by ``base_controller``) once with the paper's discrete actions and
once with ``--continuous`` (planned paths followed by the base's regulated pure pursuit
while perceiving), with the same goals, worlds, seeds and speed limits, on two scenarios:
the default mission's five goals (world 4) and ten lifelong goals of another world
(apartment_7). Prints per goal and in total: success, steps, path length, SPL and
wall-clock time per goal, the ratio of the two modes' times, and the machine. A figure, not
a test (run it by hand; about 40 minutes on 2 cores):

    python benchmarks/bench_continuous.py
    python benchmarks/bench_continuous.py --scenarios mission --json results/continuous.json
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
from pathlib import Path
from typing import Any

from bench_rehearsal import cpu_model, run_mission, table, totals, write_runs

from oval_ros.mission.cli import DEFAULT_GOALS

# (name, world seed, goals): the default mission, and ten categories of apartment_7's floor.
SCENARIOS = {
    "mission": (4, DEFAULT_GOALS),
    "apartment7": (7, "laptop,toilet,kettle,bookshelf,tv,sink,potted plant,microwave,"
                      "armchair,towel"),
}


def contacts(run: dict[str, Any]) -> int:
    """Times the simulated base touched something (sim_bridge logs each contact)."""
    log = Path(run["out"]) / "logs" / "sim_bridge.log"
    text = log.read_text(errors="replace") if log.is_file() else ""
    return text.count("blocked by an obstacle at")


def main(argv: list[str] | None = None) -> int:
    """Both modes on each scenario; 0 when every run ended normally."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenarios", default=",".join(SCENARIOS),
                   help=f"comma list of {', '.join(SCENARIOS)}")
    p.add_argument("--modes", default="discrete,continuous",
                   help="comma list of discrete, continuous (one alone: no ratio)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--resolution", default="320x240")
    p.add_argument("--max-steps", type=int, default=500)
    p.add_argument("--detector-latency", type=float, default=0.2)
    p.add_argument("--domain-id", type=int, default=44)
    p.add_argument("--json", type=Path, default=None, help="write every run's summary here")
    p.add_argument("--work", type=Path, default=None,
                   help="keep each run's report folder here (default: a temporary folder)")
    args = p.parse_args(argv)
    names = [n.strip() for n in args.scenarios.split(",") if n.strip()]
    modes = {m.strip() for m in args.modes.split(",") if m.strip()}
    if not modes or modes - {"discrete", "continuous"}:
        p.error(f"--modes: discrete and/or continuous, got {args.modes!r}")
    unknown = sorted(set(names) - set(SCENARIOS))
    if unknown:
        p.error(f"unknown scenarios {unknown}")
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    print(f"machine: {cpu_model()}, {os.cpu_count()} CPUs, {platform.system()} "
          f"{platform.machine()}, Python {platform.python_version()}")
    runs: list[dict[str, Any]] = []
    lines: list[str] = []
    with tempfile.TemporaryDirectory(prefix="oval_continuous_") as tmp:
        work = args.work or Path(tmp)
        for s, name in enumerate(names):
            world, goals = SCENARIOS[name]
            mission = argparse.Namespace(goals=goals, world_seed=world, seed=args.seed,
                                         resolution=args.resolution, max_steps=args.max_steps)
            goal_list = [g.strip() for g in goals.split(",")]
            pair = []
            for m, (mode, extra) in enumerate((("discrete", []), ("continuous",
                                                                  ["--continuous"]))):
                if mode not in modes:
                    continue
                label = f"{name} {mode}"
                run = run_mission(label.replace(" ", "_"), ["--rehearsal", "--detector-latency",
                                  f"{args.detector_latency:g}", *extra], mission, work,
                                  args.domain_id + 2 * s + m)
                run["label"], run["scenario"], run["mode"] = label, name, mode
                run["contacts"] = contacts(run)
                pair.append(run)
                ok, spl, steps, path, seconds = totals(run)
                print(f"{label}: exit {run['exit_code']}, {ok}/{len(goal_list)} goals, SPL "
                      f"{spl:.3f}, {steps} steps, {path:.1f} m, {seconds:.0f} s of goals, "
                      f"{run['contacts']} contacts", flush=True)
                if "tail" in run:
                    print(run["tail"])
            runs += pair
            lines += ["", f"## {name} (world {world})", "", *table(pair, goal_list),
                      "", "contacts with obstacles: " + ", ".join(
                          f"{r['mode']} {r['contacts']}" for r in pair)]
            if len(pair) < 2:
                continue
            t_discrete, t_continuous = totals(pair[0])[4], totals(pair[1])[4]
            if t_continuous > 0:
                lines.append(f"\nwall-clock time per goal, discrete / continuous: "
                             f"{t_discrete / t_continuous:.1f}x")
    print("\n".join(lines))
    write_runs(args.json, runs)
    return 0 if all(r["exit_code"] == 0 for r in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
