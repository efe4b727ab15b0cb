"""The discrete action space of the paper (Habitat ObjectNav order), shared by sim and planner."""

from __future__ import annotations

import math
from enum import IntEnum

FORWARD_STEP_M = 0.25
TURN_ANGLE_RAD = math.radians(30.0)
TILT_ANGLE_RAD = math.radians(30.0)


class Action(IntEnum):
    """Action codes; the integer values are what travels on the wire."""

    STOP = 0
    MOVE_FORWARD = 1
    TURN_LEFT = 2
    TURN_RIGHT = 3
    LOOK_UP = 4
    LOOK_DOWN = 5
