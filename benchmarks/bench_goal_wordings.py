"""How well typed goals resolve to the simulator's categories, per layer configuration.

For every configuration (lexicon only; the default install's layers: lexicon, spelling,
embedding; and with the packaged WordNet) prints the share of the wording set
resolved to the right category, the false matches (wrong category, or a negative resolved
to any), the right ones per layer and per kind of wording, the time per resolution, and
every wording that was not right, per half for a set with development / held-out halves.
Run from the repository root: ``PYTHONPATH=. python benchmarks/bench_goal_wordings.py``
(``--wordings oval_ros/data/goal_wordings_fresh.yaml`` for the set written for
generalisation).
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

from oval_ros.goals.embedding import ConceptMatcher
from oval_ros.goals.resolution import GoalResolver
from oval_ros.goals.synonyms import LayerUnavailableError, SynonymProvider, WordNetLayer
from oval_ros.goals.wordings import (
    DEFAULT_WORDINGS,
    FRESH_WORDINGS,
    WordingResult,
    judge,
    load_wordings,
    summarise,
)


def configurations() -> dict[str, GoalResolver]:
    """The resolvers compared (WordNet only where its packaged data is readable)."""
    lexicon_only = SynonymProvider()
    out = {"lexicon only": GoalResolver(lexicon_only, spelling=False),
           "lexicon+spelling+embedding": GoalResolver(
               SynonymProvider(), ConceptMatcher(lexicon_only.lexicon.groups))}
    wordnet = WordNetLayer()
    try:
        wordnet.knows("cup")
    except LayerUnavailableError as exc:
        print(f"WordNet configuration skipped: {exc}")
        return out
    out["lexicon+spelling+wordnet+embedding"] = GoalResolver(
        SynonymProvider(extra_layers=[wordnet]), ConceptMatcher(lexicon_only.lexicon.groups))
    return out


def report(name: str, results: list[WordingResult], per_ms: float, quiet: bool) -> None:
    """One configuration's figures on one set (or half)."""
    s = summarise(results)
    print(f"\n== {name}: {s.right}/{s.n} right ({s.right / s.n:.1%}), "
          f"{s.wrong} wrong category, {s.ambiguous} ambiguous ({s.ambiguous_right} with "
          f"the category among them), {s.n - s.right - s.wrong - s.ambiguous} unresolved, "
          f"{s.negatives_matched}/{s.negatives} negatives matched "
          f"({s.negatives_ambiguous} ambiguous); false matches {s.false_matches}/"
          f"{s.n + s.negatives} "
          f"({s.false_matches / (s.n + s.negatives):.1%}); {per_ms:.2f} ms per wording")
    print("   right by layer: " + ", ".join(f"{k} {v}" for k, v in
                                             sorted(s.right_by_layer.items())))
    print("   right by kind:  " + ", ".join(f"{k} {a}/{b}" for k, (a, b) in
                                             s.right_by_kind.items()))
    if not quiet:
        for r in results:
            if r.verdict != "right" and not (r.wording.category is None
                                             and r.verdict == "unresolved"):
                print(f"   {r.verdict:10s} {r.wording.text!r} ({r.wording.category}, "
                      f"{r.wording.kind}) -> {r.resolved.goal!r} via "
                      f"{r.resolved.via or '-'}"
                      + (f" among {', '.join(r.resolved.competing)}"
                         if r.resolved.ambiguous else ""))


def main() -> None:
    """Print every configuration's figures (per half for a set with halves)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quiet", action="store_true", help="no per-wording lines")
    parser.add_argument("--wordings", type=Path, default=DEFAULT_WORDINGS,
                        help=f"wording set (default {DEFAULT_WORDINGS.name}; "
                             f"{FRESH_WORDINGS.name} has development / held-out halves)")
    args = parser.parse_args()
    print(f"machine: {platform.machine()}, python {platform.python_version()}; "
          f"set {args.wordings.name}")
    wordings = load_wordings(args.wordings)
    halves = sorted({w.split for w in wordings})
    for name, resolver in configurations().items():
        resolver.resolve("warm up the layers: zyxw")
        t0 = time.perf_counter()
        results = [judge(resolver, w) for w in wordings]
        per = (time.perf_counter() - t0) / len(wordings) * 1e3
        for half in halves:
            report(f"{name}{f' [{half}]' if half else ''}",
                   [r for r in results if r.wording.split == half], per, args.quiet)


if __name__ == "__main__":
    main()
