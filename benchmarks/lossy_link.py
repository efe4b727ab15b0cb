"""The mission's graph split across a lossy, delayed link: the drivers (sim_bridge,
auto_labeller) in one network namespace, mapping, memory, navigation and the client in
another, joined by a TUN relay that drops each packet with the given probability and
delays the rest (oval_testing.lossy_link, oval_testing.split_mission).

One mission per loss (default 0 %, 1 %, 5 % at 50 ms each way): per run SR, steps, wall
seconds per step, depth frames a reader in B received whole, the drops mapping and memory
counted, packets relayed and dropped each way, wall time; then the machine. With
``--best-effort`` the sensor subscriptions are best-effort (a frame missing one fragment is
lost whole) instead of the reproducible graph's reliable ones. Needs root.

Run: source scripts/env.sh && python benchmarks/lossy_link.py [--losses 0,0.01,0.05]
     [--delay 0.05] [--goals cup,...] [--best-effort] [--domain-id 23] [--out DIR]
Exit status 1 when a mission did not complete.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import tempfile
from pathlib import Path

# oval_testing (test support, never installed) lives at the repository root.
sys.path.append(str(Path(__file__).resolve().parents[1]))

from flood import machine

from oval_ros.mission.cli import DEFAULT_GOALS
from oval_testing.lossy_link import unavailable
from oval_testing.split_mission import format_result, result_dict, run_split


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--losses", default="0,0.01,0.05", help="packet loss per run (0..1)")
    p.add_argument("--delay", type=float, default=0.05, help="one-way delay (s)")
    p.add_argument("--goals", default=DEFAULT_GOALS, help="comma-separated goals")
    p.add_argument("--seed", type=int, default=0, help="labeller, agent and relay seed")
    p.add_argument("--best-effort", action="store_true",
                   help="best-effort sensor subscriptions (default: reliable)")
    p.add_argument("--goal-timeout", type=float, default=600.0)
    p.add_argument("--domain-id", type=int, default=23,
                   help="ROS_DOMAIN_ID inside the namespaces")
    p.add_argument("--out", type=Path, default=None, help="logs and results.json here")
    args = p.parse_args(argv)
    # SIGTERM unwinds like Ctrl-C, so the graphs stop and the link is torn down.
    signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(143))
    reason = unavailable()
    if reason:
        print(f"lossy_link: cannot run: {reason}", file=sys.stderr)
        return 2
    out = args.out or Path(tempfile.mkdtemp(prefix="oval_lossy_"))
    goals = [g.strip() for g in args.goals.split(",") if g.strip()]
    results = []
    for loss in (float(v) for v in args.losses.split(",")):
        result = run_split(out / f"loss{loss:g}", goals, loss, args.delay, args.domain_id,
                           args.seed, not args.best_effort, args.goal_timeout)
        print(format_result(result), flush=True)
        results.append(result)
    print(f"machine: {machine()}")
    (out / "results.json").write_text(json.dumps([result_dict(r) for r in results], indent=1))
    print(f"results and logs: {out}")
    return 0 if all(not r.error and len(r.goals) == len(goals) for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
