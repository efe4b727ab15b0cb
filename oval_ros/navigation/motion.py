"""What the agent asks of the base in continuous mode (no ROS).

In the discrete mode (the paper's, the benchmark's) the agent yields one
:class:`~oval_ros.actions.Action` at a time. In continuous mode it yields a :class:`Motion`
instead: a planned path on the current map (map frame) to follow, then a turn in place, which
a path follower on the base executes while the agent keeps perceiving. The agent yields a
motion again at every re-decision; the same motion again means "keep going", a different one
replaces it without stopping (preemption).

:func:`motion_cost` charges a motion against the step budget in the discrete mode's units,
so that ``max_steps`` buys as much driving in both modes: a step is 0.25 m of travel or a
30° turn, and every decision costs a tenth of a step, so a robot that cannot move still ends
its goal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from oval_ros.actions import FORWARD_STEP_M, TURN_ANGLE_RAD
from oval_ros.geometry import wrap_angle

DECISION_COST = 0.1


@dataclass(frozen=True)
class Motion:
    """Follow ``path`` (map-frame waypoints (x, y), m; empty: stay), then turn ``spin`` rad in
    place (+ = left; may exceed a half turn) at most ``spin_speed`` rad/s (0: the base's
    limit); ``every_frame``: the agent wants a percept of every camera frame while it runs
    (verification's views), not one per re-decision."""

    path: tuple[tuple[float, float], ...] = ()
    spin: float = 0.0
    every_frame: bool = False
    spin_speed: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.spin_speed) and self.spin_speed >= 0.0):
            raise ValueError("a motion's spin_speed must be >= 0")
        if not math.isfinite(self.spin) or not all(
                math.isfinite(v) for point in self.path for v in point):
            raise ValueError("a motion's path and spin must be finite")


def motion_cost(before: tuple[float, float, float], after: tuple[float, float, float]) -> float:
    """Step-equivalents between two poses (x, y, yaw): distance / 0.25 m + |Δyaw| / 30°, plus
    one decision."""
    travelled = math.hypot(after[0] - before[0], after[1] - before[1])
    turned = abs(wrap_angle(after[2] - before[2]))
    return travelled / FORWARD_STEP_M + turned / TURN_ANGLE_RAD + DECISION_COST
