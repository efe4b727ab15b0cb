"""Chaos during a lifelong run: the mission's graph, ``--kills`` seeded SIGKILL + restarts
of a random node (auto_labeller, mapping or memory) at seeded moments (the k-th status of
a goal), against an undisturbed run of the same goals and seed.

Prints each goal of both runs, each kill (for the memory: entries published before it and
those missing from its database), SR and SPL of both, the targets (SR within one goal of
the undisturbed run, no node but the killed ones restarted, every published entry stored,
the map rebuilt) and the machine. Goals are drawn (seeded) from the categories of the
floor's objects. See :mod:`oval_testing.chaos`.

Run: source scripts/env.sh && python benchmarks/chaos.py [--goals 20] [--kills 3]
     [--seed 0] [--world-seed 4] [--domain-id 48] [--out reports/chaos]
Exit status 1 when a target is missed.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

# oval_testing (test support, never installed) lives at the repository root.
sys.path.append(str(Path(__file__).resolve().parents[1]))

from flood import machine

from oval_testing.chaos import format_result, lifelong_goals, plan_kills, run_chaos
from sim_bridge.world_generator import generate_world


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--goals", type=int, default=20, help="goals of the lifelong run")
    p.add_argument("--kills", type=int, default=3, help="SIGKILL + restarts in the run")
    p.add_argument("--seed", type=int, default=0, help="goals, kills, labeller and agent")
    p.add_argument("--world-seed", type=int, default=4)
    p.add_argument("--floor", type=int, default=0)
    p.add_argument("--resolution", default="320x240")
    p.add_argument("--domain-id", type=int, default=48,
                   help="private ROS_DOMAIN_ID (below the test suite's 61-101)")
    p.add_argument("--out", type=Path, default=Path("reports") / "chaos")
    args = p.parse_args(argv)
    if args.goals < 1 or args.kills < 0:
        p.error("--goals must be >= 1 and --kills >= 0")
    world = generate_world(args.world_seed)
    goals = lifelong_goals([o.category for o in world.objects if o.floor == args.floor],
                           args.goals, args.seed)
    plan = plan_kills(args.seed, args.goals, args.kills)
    print(f"goals: {goals}")
    print(f"kills: {[(k.node, k.goal + 1, k.status) for k in plan]} (node, goal, status)")
    print(f"machine: {machine()}", flush=True)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    common = {"goals": goals, "seed": args.seed, "domain_id": args.domain_id,
              "world_seed": args.world_seed, "floor": args.floor,
              "resolution": args.resolution}
    runs = {}
    for name, kills in (("undisturbed", []), ("chaos", plan)):
        print(f"--- {name}", flush=True)
        start = time.monotonic()
        runs[name] = run_chaos(args.out / f"{stamp}-{name}", plan=kills,
                               say=lambda line: print(line, flush=True), **common)
        print(f"{format_result(name, runs[name])} ({time.monotonic() - start:.0f} s)",
              flush=True)
    calm, chaos = runs["undisturbed"], runs["chaos"]
    problems = chaos.problems(args.goals) + [f"undisturbed run: {p}"
                                             for p in calm.problems(args.goals)]
    successes = [sum(r.success for r in run.records) for run in (calm, chaos)]
    if abs(successes[0] - successes[1]) > 1:
        problems.append(f"SR differs by more than one goal: {successes[0]} vs "
                        f"{successes[1]} successes")
    print(f"SR {calm.success_rate:.2f} -> {chaos.success_rate:.2f}, mean SPL "
          f"{calm.mean_spl:.3f} -> {chaos.mean_spl:.3f} (undisturbed -> chaos)")
    print("targets: " + ("all met" if not problems else "; ".join(problems)))
    print(f"machine at the end: {machine()}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
