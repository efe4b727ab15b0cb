"""Console-script entry points (setup.py ``EXECUTABLES``).

Each takes over SIGINT before it imports its module, because those imports (rclpy, numpy,
scipy, pybullet) take a second or more: with Python's default handler a Ctrl-C there ended
the process by a ``KeyboardInterrupt`` traceback from inside an import. Taking SIGINT over
also undoes an inherited SIG_IGN (a background job of a script, ``nohup``), which would
leave a node that nothing but SIGKILL stops. This module imports nothing heavy: only the
interpreter's own start-up (~45 ms) comes before its handler.

A node then runs :func:`oval_ros.node_kit.common.run_node`, which replaces the handler with
one that stops the spin loop; a CLI gets Python's ``KeyboardInterrupt`` back, which it turns
into its own clean stop (exit 130).
"""

from __future__ import annotations

import importlib
import os
import signal
from collections.abc import Callable
from types import FrameType
from typing import Any

# What a CLI returns when Ctrl-C stops it (128 + SIGINT, as shells report it).
EXIT_INTERRUPTED = 128 + signal.SIGINT


def _exit_now(code: int) -> Callable[[int, FrameType | None], None]:
    def handler(_signum: int, _frame: FrameType | None) -> None:
        # Only imports run before a node's or CLI's main: nothing opened, nothing to flush.
        os._exit(code)
    return handler


def _node(module: str) -> Callable[[], None]:
    """The entry of a node executable: SIGINT and SIGTERM end it quietly with exit 0 until
    run_node takes them over; once the node is torn down they are ignored, so the
    interpreter's exit (whose last step gives SIGINT back its default) cannot be cut."""

    def main() -> None:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, _exit_now(0))
        importlib.import_module(module).main()
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
    main.__doc__ = f"Entry point of the node in {module}."
    return main


def _cli(module: str) -> Callable[[], Any]:
    """The entry of a CLI: Ctrl-C during its imports exits 130 quietly; then it gets
    Python's KeyboardInterrupt (even where SIGINT was inherited ignored), and one that its
    main lets through still exits 130 without a traceback."""

    def main() -> Any:
        signal.signal(signal.SIGINT, _exit_now(EXIT_INTERRUPTED))
        loaded = importlib.import_module(module)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        try:
            return loaded.main()
        except KeyboardInterrupt:
            return EXIT_INTERRUPTED
        finally:
            signal.signal(signal.SIGINT, signal.SIG_IGN)  # its exit code is decided
    main.__doc__ = f"Entry point of the command in {module}."
    return main


sim_bridge = _node("sim_bridge.node")
auto_labeller = _node("sim_bridge.labeller_node")
sim_detection_server = _node("sim_bridge.detection_server_node")
mapping = _node("oval_ros.nodes.mapping_node")
memory = _node("oval_ros.nodes.memory_node")
navigation = _node("oval_ros.nodes.navigation_node")
base_controller = _node("oval_ros.nodes.base_controller_node")
camera_pose = _node("oval_ros.nodes.camera_pose_node")
detector = _node("oval_ros.nodes.detector_node")
oval_mission = _cli("oval_ros.mission.cli")
oval_benchmark = _cli("oval_ros.benchmark.cli")
oval_goal = _cli("oval_ros.mission.goal_client")
