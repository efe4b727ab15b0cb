"""Fit the embedding's ambiguity bound on the development half of the fresh wording set.

Prints every development wording the embedding decides (nearest concept, runner-up, score,
lead, accepted) and the fitted ``ambiguous_margin`` (oval_testing.goal_ambiguity); the held-
out half is never read. Run from the repository root:
``PYTHONPATH=. python benchmarks/fit_goal_ambiguity.py``.
"""

from __future__ import annotations

import argparse

from oval_ros.goals.embedding import EmbeddingConfig
from oval_testing.goal_ambiguity import development_leads, fitted_margin


def main() -> None:
    """Print the leads and the fitted bound next to the shipped one."""
    argparse.ArgumentParser(description=__doc__.split("\n")[0]).parse_args()
    leads = development_leads()
    for lead in leads:
        print(f"{lead.text!r:28} expected {lead.expected or '-':14} nearest {lead.concept:14} "
              f"runner-up {lead.runner_up:14} score {lead.score:.3f} lead {lead.margin:.3f}"
              f"{' accepted' if lead.accepted else ''}{' right' if lead.right else ''}")
    print(f"fitted ambiguous_margin {fitted_margin(leads):.2f} "
          f"(shipped {EmbeddingConfig.ambiguous_margin:.2f})")


if __name__ == "__main__":
    main()
