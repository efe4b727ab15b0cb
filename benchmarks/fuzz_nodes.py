"""Fuzz every node's inputs: per interface, inputs tried / crashes / refusals.

Starts the whole graph as installed processes (see :mod:`oval_testing.fuzz_graph`),
sends ``--count`` malformed inputs per interface from ``--seed``, restarts a node that dies
and counts the death, then checks the consumers still serve a valid request. Refusals are
the answers with success / accepted false (services, the action) and the drops the
consumer nodes logged during the stream (topics; every node runs with
OVAL_DROP_LOG_PERIOD=0, so each drop is one log line); "guarded" are callbacks that raised
and were caught by the last-resort guard (bugs to fix, not crashes).

Run: source scripts/env.sh && python benchmarks/fuzz_nodes.py [--count 1000] [--seed 1]
     [--only map,camera/pose] [--domain-id 55] [--out reports/fuzz]
Exit status 1 when a node crashed, did not answer or failed its check afterwards.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import sys
import tempfile
import time
from pathlib import Path

# oval_testing (test support, never installed) lives at the repository root.
sys.path.append(str(Path(__file__).resolve().parents[1]))

from oval_testing.fuzz import FuzzLimits
from oval_testing.fuzz_graph import TARGETS, FuzzGraph, TargetReport, default_env


def machine() -> str:
    """The machine the figures come from."""
    return (f"{platform.machine()} | {' '.join(platform.uname()[:3])} | {os.cpu_count()} "
            f"CPUs | Python {sys.version.split()[0]}")


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--count", type=int, default=1000, help="inputs per interface")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--only", default="", help="comma-separated interfaces (default: all)")
    p.add_argument("--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", 55)))
    p.add_argument("--max-bytes", type=int, default=FuzzLimits.max_bytes,
                   help="largest array in one generated message")
    p.add_argument("--out", type=Path, default=None,
                   help="folder for logs and report.json (default: a temporary folder)")
    args = p.parse_args(argv)
    names = [n.strip() for n in args.only.split(",") if n.strip()]
    known = {t.name for t in TARGETS}
    if unknown := [n for n in names if n not in known]:
        p.error(f"--only: unknown interfaces {unknown}; known: {sorted(known)}")
    if args.count < 1 or not 0 <= args.domain_id <= 101:
        p.error("--count must be >= 1 and --domain-id in 0..101")
    args.targets = [t for t in TARGETS if not names or t.name in names]
    return args


def row(r: TargetReport) -> str:
    """One table row: interface, tried, crashes, refusals (answered / logged), time."""
    crashes = sum(r.crashes.values())
    answered = f"{r.refused}/{r.answered}" if r.answered or r.unanswered else "-"
    return (f"{r.target:32s} {r.tried:6d} {crashes:7d} {answered:>11s} "
            f"{r.refusals_logged():8d} {r.guarded():7d} {r.unanswered:10d} {r.seconds:7.1f}")


def _terminate(signum: int, _frame: object) -> None:
    raise KeyboardInterrupt(f"signal {signum}")  # so that the graph is closed on the way out


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    signal.signal(signal.SIGTERM, _terminate)
    out = args.out or Path(tempfile.mkdtemp(prefix="oval_fuzz_"))
    out.mkdir(parents=True, exist_ok=True)
    print(f"fuzz_nodes: seed {args.seed}, {args.count} inputs per interface, "
          f"{len(args.targets)} interfaces, ROS_DOMAIN_ID {args.domain_id}, logs in {out}")
    print(f"machine: {machine()}")
    graph = FuzzGraph(out, args.seed, default_env(args.domain_id), restart=True,
                      limits=FuzzLimits(max_bytes=args.max_bytes))
    reports: list[TargetReport] = []
    failed = False
    t0 = time.monotonic()
    try:
        graph.start()
        print(f"graph ready in {time.monotonic() - t0:.1f} s")
        print(f"{'interface':32s} {'tried':>6s} {'crashes':>7s} {'refused/ans':>11s} "
              f"{'dropped':>8s} {'guarded':>7s} {'unanswered':>10s} {'time s':>7s}")
        for target in args.targets:
            graph.ensure_alive()
            report = graph.run(target, args.count)
            graph.ensure_alive()
            report.unhealthy = {n: why for n, why in graph.health(target.nodes).items() if why}
            reports.append(report)
            print(row(report), flush=True)
            if report.slowest[0] > 1.0:
                print(f"    slowest input {report.slowest[0]:.1f} s: {report.slowest[1]}")
            for note in report.crash_notes[:3]:
                print("    crash: " + note.replace("\n", "\n        "))
            for node, why in report.unhealthy.items():
                print(f"    unhealthy {node}: {why}")
            failed |= bool(report.crashes or report.unhealthy or report.unanswered)
            graph.recover(list(report.unhealthy))
    finally:
        codes = graph.close()
    print(f"exit codes: {codes}; total {time.monotonic() - t0:.0f} s")
    (out / "report.json").write_text(json.dumps([{
        "interface": r.target, "tried": r.tried, "answered": r.answered,
        "refused": r.refused, "unanswered": r.unanswered, "crashes": dict(r.crashes),
        "crash_notes": r.crash_notes, "drops": {n: dict(c) for n, c in r.drops.items()},
        "unhealthy": r.unhealthy, "families": dict(r.families), "seconds": r.seconds,
        "slowest": list(r.slowest),
    } for r in reports], indent=1) + "\n")
    print(f"report: {out / 'report.json'}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
