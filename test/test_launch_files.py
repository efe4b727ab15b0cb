"""The launch files are the graphs oval_mission starts: rendered from one description.

``launch`` and ``launch_ros`` are not on PyPI: each committed launch file is executed here
against small stand-ins of the three modules it imports, which record the nodes it declares.
"""

from __future__ import annotations

import sys
import types
from pathlib import Path
from typing import Any

import pytest
from conftest import ROOT

from oval_ros.mission.graphs import NodeSpec, format_value
from oval_ros.mission.launch_files import LAUNCH_FILES, render

LAUNCH = ROOT / "launch"
SHARE = "/opt/share/oval_ros"


def declared_nodes(path: Path, monkeypatch: pytest.MonkeyPatch) -> list[dict[str, Any]]:
    """The keyword arguments of every ``Node(...)`` the launch file's description holds."""
    nodes: list[dict[str, Any]] = []

    class Node:
        def __init__(self, **kwargs: Any) -> None:
            nodes.append(kwargs)

    class LaunchDescription:
        def __init__(self, actions: list[Any]) -> None:
            self.actions = actions

    fakes = {
        "launch": {"LaunchDescription": LaunchDescription},
        "launch_ros": {},
        "launch_ros.actions": {"Node": Node},
        "ament_index_python": {},
        "ament_index_python.packages": {
            "get_package_share_directory": lambda pkg: SHARE if pkg == "oval_ros" else "",
        },
    }
    for name, attributes in fakes.items():
        module = types.ModuleType(name)
        module.__dict__.update(attributes)
        monkeypatch.setitem(sys.modules, name, module)
    namespace: dict[str, Any] = {"__name__": "launch_file"}
    exec(compile(path.read_text(), str(path), "exec"), namespace)
    description = namespace["generate_launch_description"]()
    assert len(description.actions) == len(nodes)
    return nodes


@pytest.mark.parametrize("name", sorted(LAUNCH_FILES))
def test_committed_launch_file_is_the_rendering_of_its_graph(name: str) -> None:
    assert (LAUNCH / name).read_text() == render(name), (
        f"launch/{name} is stale: run `python -m oval_ros.mission.launch_files`")


@pytest.mark.parametrize("name", sorted(LAUNCH_FILES))
def test_launch_file_declares_the_graph_nodes_files_and_remaps(
    name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    graph: list[NodeSpec] = LAUNCH_FILES[name][1]()
    nodes = declared_nodes(LAUNCH / name, monkeypatch)
    assert [n["executable"] for n in nodes] == [s.executable for s in graph]
    for node, spec in zip(nodes, graph, strict=True):
        assert node["package"] == "oval_ros" and node["name"] == spec.name
        files = [p for p in node["parameters"] if isinstance(p, str)]
        assert files == [f"{SHARE}/config/{f}" for f in spec.params_files], spec.name
        values = [p for p in node["parameters"] if isinstance(p, dict)]
        assert values == ([dict(spec.parameters)] if spec.parameters else []), spec.name
        assert tuple(node.get("remappings", ())) == spec.remaps, spec.name


@pytest.mark.parametrize("name", sorted(LAUNCH_FILES))
def test_every_parameters_file_of_a_graph_ships(name: str) -> None:
    for spec in LAUNCH_FILES[name][1]():
        for file in spec.params_files:
            assert (ROOT / "config" / file).is_file(), (spec.name, file)


def test_command_line_values_read_back_as_their_types() -> None:
    import yaml

    for value in (True, False, 3, 0.2, "base_controller/execute", "1.0", "true", "", "it's"):
        assert yaml.safe_load(format_value(value)) == value, value


def test_mission_graph_is_the_launch_graph_plus_per_run_values(tmp_path: Path) -> None:
    from oval_ros.mission.cli import mission_graph, parse_args
    from oval_ros.mission.graphs import rehearsal_graph, simulated_graph

    for options, graph in (([], simulated_graph()), (["--rehearsal"], rehearsal_graph())):
        started = mission_graph(parse_args(options), tmp_path)
        assert [(s.executable, s.params_files, s.remaps) for s in started] == [
            (s.executable, s.params_files, s.remaps) for s in graph]
        for run, launched in zip(started, graph, strict=True):
            # Only the run's world, database and scene key are added.
            extra = set(run.parameters) - set(launched.parameters)
            assert extra <= {"world_seed", "floor", "width", "height", "load_on_start",
                             "db_path", "scene_key"}, run.name
