"""The default mission stepped vs rehearsed on the real robot's graph, side by side.

Runs ``oval_mission`` once on the stepped simulator and once per detector latency with
``--rehearsal`` (the simulator as a velocity-driven base publishing only what drivers
publish, detections from the ``detector`` node through the stand-in model server, the camera
pose from odometry, the actions driven by ``base_controller``), with the same goals, world
and seeds, and prints per goal and in total: success, steps, path length, SPL and wall-clock
time, and the machine it ran on. A figure, not a test (run it by hand):

    python benchmarks/bench_rehearsal.py                  # latencies 0.2, 1 and 2 s
    python benchmarks/bench_rehearsal.py --latencies 0.2 --json results/rehearsal.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from oval_ros.mission.cli import DEFAULT_GOALS
from oval_ros.mission.graph import executable


def cpu_model() -> str:
    """The CPU's model name (Linux), else the platform's processor string."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def run_mission(label: str, extra: list[str], args: argparse.Namespace, work: Path,
                domain: int) -> dict[str, Any]:
    """One ``oval_mission`` run; its summary plus the run's wall-clock seconds."""
    out = work / label
    cmd = [executable("oval_mission"), "--goals", args.goals, "--world-seed",
           str(args.world_seed), "--seed", str(args.seed), "--resolution", args.resolution,
           "--max-steps", str(args.max_steps), "--domain-id", str(domain),
           "--out", str(out), *extra]
    t0 = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    wall = time.monotonic() - t0
    summary_file = out / "summary.json"
    summary = json.loads(summary_file.read_text()) if summary_file.is_file() else {"goals": []}
    summary.update(label=label, exit_code=proc.returncode, wall_s=wall, out=str(out))
    if proc.returncode != 0:
        summary["tail"] = proc.stdout[-2000:] + proc.stderr[-2000:]
    return summary


def totals(summary: dict[str, Any]) -> tuple[int, float, int, float, float]:
    """Successes, mean SPL, steps, path length and goal seconds of one run."""
    goals = summary["goals"]
    n = max(len(goals), 1)
    return (sum(bool(g["success"]) for g in goals), sum(g["spl"] for g in goals) / n,
            sum(int(g["steps"]) for g in goals), sum(g["path_length"] for g in goals),
            sum(g["seconds"] for g in goals))


def table(runs: list[dict[str, Any]], goals: list[str]) -> list[str]:
    """Markdown: one row per run and goal, then one row of totals per run."""
    lines = ["| run | goal | outcome | success | steps | path (m) | SPL | time (s) |",
             "|---|---|---|---|---|---|---|---|"]
    for run in runs:
        by_goal = {g["goal"]: g for g in run["goals"]}
        for goal in goals:
            g = by_goal.get(goal)
            if g is None:
                lines.append(f"| {run['label']} | {goal} | not run | - | - | - | - | - |")
                continue
            lines.append(f"| {run['label']} | {goal} | {g['outcome']} | "
                         f"{'yes' if g['success'] else 'no'} | {g['steps']} | "
                         f"{g['path_length']:.2f} | {g['spl']:.3f} | {g['seconds']:.0f} |")
    lines += ["", "| run | SR | mean SPL | steps | path (m) | goal time (s) | exit |",
              "|---|---|---|---|---|---|---|"]
    for run in runs:
        ok, spl, steps, path, seconds = totals(run)
        lines.append(f"| {run['label']} | {ok}/{len(goals)} | {spl:.3f} | {steps} | "
                     f"{path:.2f} | {seconds:.0f} | {run['exit_code']} |")
    return lines


def write_runs(path: Path | None, runs: list[dict[str, Any]]) -> None:
    """Every run's summary, with the machine, as JSON at ``path`` (None: nowhere)."""
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({"machine": cpu_model(), "cpus": os.cpu_count(),
                                    "runs": runs}, indent=1) + "\n")


def main(argv: list[str] | None = None) -> int:
    """Run the stepped mission and one rehearsal per latency; 0 when all ran to the end."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--goals", default=DEFAULT_GOALS)
    p.add_argument("--world-seed", type=int, default=4)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--resolution", default="320x240")
    p.add_argument("--max-steps", type=int, default=500)
    p.add_argument("--latencies", default="0.2,1,2",
                   help="detector latencies of the rehearsals (s, comma-separated)")
    p.add_argument("--no-stepped", action="store_true", help="skip the stepped baseline")
    p.add_argument("--domain-id", type=int, default=43)
    p.add_argument("--json", type=Path, default=None, help="write every run's summary here")
    p.add_argument("--work", type=Path, default=None,
                   help="keep each run's report folder (logs, pictures) here (default: a "
                   "temporary folder, removed at the end)")
    args = p.parse_args(argv)
    latencies = [float(v) for v in args.latencies.split(",") if v.strip()]
    goals = [g.strip() for g in args.goals.split(",") if g.strip()]
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    print(f"machine: {cpu_model()}, {os.cpu_count()} CPUs, {platform.system()} "
          f"{platform.machine()}, Python {platform.python_version()}")
    print(f"goals {goals}, world {args.world_seed}, seed {args.seed}, {args.resolution}")
    runs: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="oval_rehearsal_") as tmp:
        work = args.work or Path(tmp)
        plan: list[tuple[str, list[str]]] = [] if args.no_stepped else [("stepped", [])]
        plan += [(f"rehearsal {lat:g} s", ["--rehearsal", "--detector-latency", f"{lat:g}"])
                 for lat in latencies]
        for i, (label, extra) in enumerate(plan):
            run = run_mission(label.replace(" ", "_"), extra, args, work, args.domain_id + i)
            run["label"] = label
            runs.append(run)
            ok, spl, steps, _, _ = totals(run)
            print(f"{label}: exit {run['exit_code']}, {ok}/{len(goals)} goals, SPL {spl:.3f}, "
                  f"{steps} steps, {run['wall_s']:.0f} s wall", flush=True)
            if "tail" in run:
                print(run["tail"])
    print("\n".join(table(runs, goals)))
    write_runs(args.json, runs)
    return 0 if all(r["exit_code"] == 0 for r in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
