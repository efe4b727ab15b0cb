"""The memory settings the memory node and the navigation node must share (no ROS).

The navigation node answers the agent's memory queries from its mirror of the memory's
entries (:mod:`oval_ros.navigation.world_view`) and applies a failed verification to it as
the memory node does: which entries are candidates (``min_share``), how they rank
(``share_step``) and what a rejection leaves (``rejection_factor``) must be the memory
node's exactly, or the two disagree about the candidates. Defined here once; both nodes
declare them with :func:`oval_ros.node_kit.shared_params.declare_shared_rule`.
"""

from __future__ import annotations

from dataclasses import dataclass

from oval_ros.memory.entry import EvidenceConfig
from oval_ros.memory.query import QueryConfig

_QUERY, _EVIDENCE = QueryConfig(), EvidenceConfig()


@dataclass(frozen=True)
class SharedRule:
    """Candidate rule and rejection shared by memory and navigation (see the module)."""

    min_share: float = _QUERY.min_share
    share_step: float = _QUERY.share_step
    rejection_factor: float = _EVIDENCE.rejection_factor

    def __post_init__(self) -> None:
        if not (0.0 <= self.min_share <= 1.0 and 0.0 < self.share_step <= 1.0
                and 0.0 <= self.rejection_factor <= 1.0):
            raise ValueError("need 0 <= min_share <= 1, 0 < share_step <= 1, "
                             "0 <= rejection_factor <= 1")

    def query(self) -> QueryConfig:
        """The memory query's candidate rule and ranking."""
        return QueryConfig(min_share=self.min_share, share_step=self.share_step)
