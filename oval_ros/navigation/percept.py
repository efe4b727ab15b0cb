"""What the agent perceives after each action, what it reads from memory, and what it
returns at the end of an episode (plain data, no ROS)."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from oval_ros.detections import Detection


@dataclass(frozen=True)
class Percept:
    """The robot's state after one action: pose (map frame, radians; ``tilt`` positive up),
    whether a MOVE_FORWARD was blocked, the newest frame's detections and image size,
    optionally the frame itself (only the vision endpoint needs it), and in continuous mode
    whether the base is still executing the last :class:`~oval_ros.navigation.motion.Motion`
    (``collided`` then says whether it ended blocked)."""

    x: float
    y: float
    yaw: float
    tilt: float
    collided: bool
    detections: tuple[Detection, ...]
    image_width: int
    image_height: int
    rgb: NDArray[np.uint8] | None = field(default=None, repr=False, compare=False)
    moving: bool = False

    @property
    def xy(self) -> tuple[float, float]:
        """Position on the ground plane."""
        return (self.x, self.y)


@dataclass(frozen=True)
class Candidate:
    """A memory entry matching the goal: entry id, label S, position X (map, m), C, the
    share of its label evidence that names the goal, rounded down to the memory query's
    share step (candidates rank by it before C), and how many observations it holds
    (verification tells by it whether the entry was in any of its views)."""

    id: int
    label: str
    position: tuple[float, float, float]
    confidence: float
    share: float = 1.0
    preferred: bool = False  # a label holds one of the goal's modifiers ("green")
    observations: int = 0
    extent: float = 0.0

    @property
    def xy(self) -> tuple[float, float]:
        """Position on the ground plane."""
        return (self.position[0], self.position[1])


class TargetKind(Enum):
    """What the agent was heading for."""

    CANDIDATE = "candidate"
    FRONTIER = "frontier"
    VIEWPOINT = "viewpoint"  # a place to look around from over unsearched space


@dataclass(frozen=True)
class Target:
    """The last target of an episode: its kind, position, and for a candidate its entry id,
    label and verification score S (None without verification)."""

    kind: TargetKind
    xy: tuple[float, float]
    entry_id: int | None = None
    label: str = ""
    score: float | None = None


class EndReason(Enum):
    """Why an episode ended."""

    VERIFIED = "verified"  # STOP after S passed the threshold
    ARRIVED = "arrived"  # STOP on arrival (verification off)
    STEP_BUDGET = "step_budget"  # the step budget ran out before any STOP


@dataclass(frozen=True)
class EpisodeOutcome:
    """The agent's own account of an episode (it never sees ground truth).

    ``memory_used``: the candidate it stopped at was already in memory when the goal was
    requested; ``candidates_tried`` counts candidates given up or rejected in this
    episode, ``frontiers_tried`` the frontier trips it started; ``steps`` counts every
    action, STOP included.
    """

    stopped: bool
    reason: EndReason
    steps: int
    candidates_tried: int
    frontiers_tried: int
    memory_used: bool
    final_target: Target | None
