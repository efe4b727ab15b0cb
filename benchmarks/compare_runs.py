"""Paired comparison of one method across two benchmark runs of the same episodes.

For example the standard setting with category names against the same episodes typed as
wordings (``oval_benchmark --goal-wordings``). Matches episodes by id and prints each run's
SR and SPL, the paired difference B - A with its bootstrap interval, the exact McNemar p,
and the verdict ("not resolved" while the interval holds 0). Run from the repository root:
``PYTHONPATH=. python benchmarks/compare_runs.py A/episodes.json B/episodes.json
[--method oval] [--method-b NAME]``; with ``--method-b`` run B's episodes are of another
method (the same file twice compares two methods of one run, paired).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from oval_ros.benchmark.metrics import ordering_verdict, paired_difference
from oval_ros.benchmark.report import load_records


def main() -> None:
    """Print the paired figures."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("a", type=Path, help="episodes.json of run A (the reference)")
    parser.add_argument("b", type=Path, help="episodes.json of run B")
    parser.add_argument("--method", default="oval")
    parser.add_argument("--method-b", help="run B's method (default: --method)")
    parser.add_argument("--setting", default="standard")
    args = parser.parse_args()
    runs = []
    for path, method in ((args.a, args.method), (args.b, args.method_b or args.method)):
        records = [r for r in load_records(path)
                   if r.method == method and r.setting == args.setting]
        if not records:
            raise SystemExit(f"{path}: no {method} episodes in the {args.setting} setting")
        runs.append(records)
        n = len(records)
        print(f"{path} {method}: n={n}, SR {sum(r.success for r in records) / n:.1%}, "
              f"SPL {sum(r.spl for r in records) / n:.3f}")
    d = paired_difference(runs[1], runs[0])
    print(f"paired B - A over {d.pairs} episodes: SR {d.sr.mean:+.1%} "
          f"[{d.sr.low:+.1%}, {d.sr.high:+.1%}], SPL {d.spl.mean:+.3f} "
          f"[{d.spl.low:+.3f}, {d.spl.high:+.3f}]; only B {d.a_only}, only A {d.b_only}, "
          f"McNemar p={d.mcnemar_p:.3f}; {ordering_verdict(d.sr)}")


if __name__ == "__main__":
    main()
