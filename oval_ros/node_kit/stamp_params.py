"""The stamp guard's parameters, declared the same way by every node that synchronises frames."""

from __future__ import annotations

from rclpy.node import Node

from oval_ros.node_kit.common import declare
from oval_ros.stamp_guard import StampGuardConfig

# The core's defaults are the parameters' defaults.
DEFAULTS = StampGuardConfig()


def declare_stamp_guard(node: Node) -> StampGuardConfig:
    """Declare ``max_future_stamp`` and ``max_backwards_stamp`` (s) and return the config.

    Read-only: the guard is built once with them. The reference clock is the node's clock
    (``/clock`` with use_sim_time, else the system clock); see :mod:`oval_ros.stamp_guard`.
    """
    return StampGuardConfig(
        max_future=declare_max_future(node),
        max_backwards=declare(node, "max_backwards_stamp", DEFAULTS.max_backwards,
                              "a stamp further behind the newest frame means the source's time "
                              "began again: the frame synchroniser resets (s); read-only: the "
                              "guard is built once with it", 0.001, 3600.0, read_only=True),
    )


def declare_max_future(node: Node) -> float:
    """Declare ``max_future_stamp`` (s, read-only) alone, for a node that refuses future
    stamps without a frame synchroniser to reset."""
    return float(declare(node, "max_future_stamp", DEFAULTS.max_future,
                         "inputs stamped further ahead of the node's clock are refused (s); "
                         "read-only: the stamp guard is built once with it", 0.001, 3600.0,
                         read_only=True))


# Covers the 10-30 ms that a real camera's colour and depth stamps differ by, below one
# period of a 30 Hz camera (33 ms); the simulator's streams share stamps, so any slop
# gives its exact sets (its frames are 0.2 s or more apart).
DEFAULT_SYNC_SLOP = 0.03


def declare_sync_slop(node: Node) -> float:
    """Declare ``sync_slop`` (s, read-only: the synchroniser is built once with it): how far
    another stream's stamp may lie from the depth frame's to be matched to it (nearest
    wins; 0 = identical stamps). See :mod:`oval_ros.sync`."""
    return float(declare(node, "sync_slop", DEFAULT_SYNC_SLOP,
                         "colour, detections, camera_info and pose are matched to the depth "
                         "frame with the nearest stamp at most this far (s; 0 = identical); "
                         "read-only: the synchroniser is built once with it", 0.0, 1.0,
                         read_only=True))
