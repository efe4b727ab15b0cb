"""Parameters two nodes must agree on, declared by one helper both call.

:func:`declare_shared_rule`: the memory query's candidate rule and the rejection factor
(:class:`oval_ros.memory.shared_rule.SharedRule`), declared by the memory node and by the
navigation node (whose memory mirror applies them). Read-only: both read them at start, a
change in one node alone would split them. Set them once for both in a ``/**:`` section.
"""

from __future__ import annotations

from rclpy.node import Node

from oval_ros.memory.shared_rule import SharedRule
from oval_ros.node_kit.common import declare

_SHARED = ("; read-only: shared by memory and navigation, a change in one alone would split "
           "them (set both in a /**: section)")


def declare_shared_rule(node: Node) -> SharedRule:
    """Declare ``min_share``, ``share_step`` and ``rejection_factor`` on ``node``."""
    d = SharedRule()
    return SharedRule(
        min_share=declare(node, "min_share", d.min_share, "candidate when this share of an "
                          "entry's evidence names the goal" + _SHARED, 0.0, 1.0,
                          read_only=True),
        share_step=declare(node, "share_step", d.share_step, "candidates rank by share in "
                           "steps of this, then by C" + _SHARED, 0.01, 1.0, read_only=True),
        rejection_factor=declare(node, "rejection_factor", d.rejection_factor, "a failed "
                                 "verification multiplies the goal's evidence by this"
                                 + _SHARED, 0.0, 1.0, read_only=True),
    )
