"""Calibrates the goal-embedding fallback's threshold and margin (oval_ros/goals/embedding.py).

Positives: every lexicon term scored with itself left out (its concept's other terms stay);
negatives: ``oval_ros/data/embedding_calibration.yaml``. Prints the grid and the rule with the
most hits whose false-match rates stay within ``--max-false-rate``; the defaults of
``EmbeddingConfig`` are this script's answer. Run from the repository root:
``PYTHONPATH=. python benchmarks/calibrate_goal_embedding.py``.
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np
import yaml

from oval_ros.goals.embedding import DEFAULT_CACHE, ConceptMatcher, calibrate
from oval_ros.goals.labels import DATA_DIR
from oval_ros.goals.synonyms import LexiconLayer


def main() -> None:
    """Print the grid and the chosen rule."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--max-false-rate", type=float, default=0.01)
    parser.add_argument("--write-cache", action="store_true",
                        help=f"also write the lexicon's term vectors to {DEFAULT_CACHE}")
    args = parser.parse_args()
    print(f"machine: {platform.machine()} {platform.processor() or ''}, "
          f"python {platform.python_version()}")
    matcher = ConceptMatcher(LexiconLayer().groups, cache=None)
    if args.write_cache:
        matcher.write_cache(DEFAULT_CACHE)
        print(f"wrote {DEFAULT_CACHE}")
    raw = yaml.safe_load((DATA_DIR / "embedding_calibration.yaml").read_text("utf-8"))
    negatives = [str(n) for n in raw["negatives"]]
    t0 = time.perf_counter()
    thresholds = [round(float(t), 2) for t in np.arange(0.30, 0.81, 0.05)]
    margins = [round(float(m), 2) for m in np.arange(0.0, 0.31, 0.05)]
    best, rows = calibrate(matcher, negatives, thresholds, margins, args.max_false_rate)
    print(f"{len(matcher.groups)} concepts, {sum(len(g) for g in matcher.groups)} terms, "
          f"{len(negatives)} negatives; {time.perf_counter() - t0:.1f} s")
    print("threshold margin  hits  wrong  negatives accepted")
    for r in rows:
        print(f"{r['threshold']:9.2f} {r['margin']:6.2f} {r['hits']:5.1%} {r['wrong']:6.1%} "
              f"{r['negatives_accepted']:8.1%}")
    print(f"chosen: threshold {best.threshold:.2f}, margin {best.margin:.2f} "
          f"(max false-match rate {args.max_false_rate:.0%})")


if __name__ == "__main__":
    main()
