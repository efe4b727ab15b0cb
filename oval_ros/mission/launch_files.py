"""Launch files rendered from the graph descriptions of :mod:`oval_ros.mission.graphs`.

``launch`` and ``launch_ros`` are not on PyPI, so the package cannot run its launch files
here; it renders them as plain Python text from the same descriptions ``oval_mission``
starts, and a test checks that the committed files under ``launch/`` are that rendering.
``python -m oval_ros.mission.launch_files [folder]`` writes them (default: ``launch/``).
"""

from __future__ import annotations

import sys
import textwrap
from collections.abc import Callable
from pathlib import Path

from oval_ros.mission.graphs import (
    NodeSpec,
    ParameterValue,
    real_robot_graph,
    rehearsal_graph,
    simulated_graph,
)

# File name -> (what it starts, the graph).
LAUNCH_FILES: dict[str, tuple[str, Callable[[], list[NodeSpec]]]] = {
    "oval_sim.launch.py": ("the stepped simulator's graph (sim_bridge, auto_labeller, "
                           "mapping, memory, navigation)", simulated_graph),
    "oval_rehearsal.launch.py": ("the real robot's graph on the simulator playing a "
                                 "velocity-driven base, without its privileged outputs",
                                 rehearsal_graph),
    "oval_real_robot.launch.py": ("the robot's nodes on a TurtleBot 4 (Create 3 base, "
                                  "OAK-D camera) with a detection model server",
                                  real_robot_graph),
}


def _value(value: ParameterValue) -> str:
    return repr(value)


def _node(spec: NodeSpec) -> str:
    files = [f"os.path.join(config, {f!r})" for f in spec.params_files]
    values = ",\n                          ".join(f"{k!r}: {_value(v)}"
                                             for k, v in spec.parameters.items())
    parameters = [*files, "{" + values + "}"] if values else files
    lines = [f"        Node(package='oval_ros', executable={spec.executable!r}, "
             f"name={spec.name!r},",
             "             output='screen',",
             "             parameters=[" + ",\n                         ".join(parameters)
             + "],"]
    if spec.remaps:
        remaps = ",\n                          ".join(f"({a!r}, {b!r})" for a, b in spec.remaps)
        lines.append(f"             remappings=[{remaps}],")
    lines[-1] = lines[-1].rstrip(",") + "),"
    return "\n".join(lines)


def render(name: str) -> str:
    """The text of launch file ``name`` (a key of :data:`LAUNCH_FILES`)."""
    title, graph = LAUNCH_FILES[name]
    nodes = "\n".join(_node(spec) for spec in graph())
    heading = "\n".join(textwrap.wrap(f"Launch {title}.", 90))
    return f'''"""{heading}

Rendered from oval_ros.mission.graphs by oval_ros.mission.launch_files: do not edit; run
`python -m oval_ros.mission.launch_files` after changing the graph (a test compares them).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch_ros.actions import Node


def generate_launch_description() -> LaunchDescription:
    config = os.path.join(get_package_share_directory('oval_ros'), 'config')
    return LaunchDescription([
{nodes}
    ])
'''


def main(argv: list[str] | None = None) -> int:
    """Write every launch file into the folder given (default ``launch/``)."""
    args = sys.argv[1:] if argv is None else argv
    folder = Path(args[0]) if args else Path("launch")
    folder.mkdir(parents=True, exist_ok=True)
    for name in LAUNCH_FILES:
        (folder / name).write_text(render(name))
        print(f"wrote {folder / name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
