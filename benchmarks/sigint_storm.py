"""SIGINT storm: every node executable interrupted ``--rounds`` times at random moments.

Each round starts the six node executables at once, feeds them (camera frames, sim/step
calls, a fake base with actions back to back for base_controller) and SIGINTs each at a
seeded moment uniform in ``--window`` seconds after its start: during its imports, its
construction, mid-spin and mid-callback (see :mod:`oval_testing.sigint_storm`).
Prints per node: runs, exit 0, other exits, hung (killed 15 s after SIGINT), runs whose
output holds a traceback, and for base_controller how many runs that sent a Twist ended
on a zero one; then the machine. A failed run's log is kept under ``--out``.

Run: source scripts/env.sh && python benchmarks/sigint_storm.py [--rounds 100] [--seed 0]
     [--window 0.3 4.0] [--bin DIR] [--out reports/sigint_storm]
Exit status 1 when any run did not end cleanly.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

# oval_testing (test support, never installed) lives at the repository root.
sys.path.append(str(Path(__file__).resolve().parents[1]))

from oval_testing.sigint_storm import StormReport, run_storm


def machine() -> str:
    """The machine the figures come from."""
    return (f"{platform.machine()} | {' '.join(platform.uname()[:3])} | {os.cpu_count()} "
            f"CPUs | Python {sys.version.split()[0]}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--rounds", type=int, default=100, help="SIGINTs per node")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--window", type=float, nargs=2, default=(0.3, 4.0),
                   metavar=("FROM", "TO"), help="seconds after start the SIGINT falls in")
    p.add_argument("--bin", type=Path, default=None,
                   help="folder of the executables to storm (default: the installed ones)")
    p.add_argument("--out", type=Path, default=None,
                   help="folder for the logs (default: a temporary folder)")
    args = p.parse_args(argv)
    if args.rounds < 1 or not 0.0 <= args.window[0] <= args.window[1]:
        p.error("--rounds must be >= 1 and 0 <= FROM <= TO")
    out = args.out or Path(tempfile.mkdtemp(prefix="sigint_storm_"))
    began = time.monotonic()

    def progress(r: int, report: StormReport) -> None:
        bad = len(report.failures())
        print(f"round {r + 1}/{args.rounds}: {bad} unclean so far "
              f"({time.monotonic() - began:.0f} s)", flush=True)
    report = run_storm(args.rounds, args.seed, tuple(args.window), out, bin_dir=args.bin,
                       progress=progress)
    print(report.table())
    for o in report.failures():
        print(f"unclean: {o.node} SIGINT at {o.delay:.2f} s: exit {o.code}, traceback "
              f"{o.traceback}, last Twist {o.last_twist}; log {o.log}")
    for o in report.outcomes:  # keep only the logs worth reading
        if o.clean and o.log is not None:
            o.log.unlink()
    print(f"seed {args.seed}, window {args.window[0]:g}-{args.window[1]:g} s, "
          f"{time.monotonic() - began:.0f} s")
    print(f"machine: {machine()}")
    return 1 if report.failures() else 0


if __name__ == "__main__":
    sys.exit(main())
