"""Arrows only downward: layers import only what lies below them.

From the bottom: the robot's core (no ROS, no simulator); the generic ROS helpers and the
message conversion (``oval_ros.node_kit``, ``ros_convert``, ``qos``); the robot's node
adapters (``oval_ros.nodes``); beside them the simulator (``sim_bridge``: core and ROS
helpers, never the robot's nodes); the evaluators (``oval_ros.benchmark``, ``mission``),
the only installed code that may import the simulator's ground truth; on top the test
tooling (``oval_testing``, ``benchmarks/``), which nothing installed imports. Checked
statically (each import statement, with its file and line) and by importing every module of
a layer in a fresh interpreter (imports made on the way count too).
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys

import pytest
from conftest import ROOT

SIMULATOR = ("sim_bridge",)
ROS = ("rclpy", "rcl_interfaces", "builtin_interfaces", "oval_interfaces", "rosidl",
       "rosbags", "action_msgs")


def is_ros(module: str) -> bool:
    top = module.split(".")[0]
    return top in ROS or top.endswith(("_msgs", "_srvs"))


def is_simulator(module: str) -> bool:
    return module.split(".")[0] in SIMULATOR


def imported_modules(source: str, package: str, names: bool = False) -> list[tuple[int, str]]:
    """(line, module) of every import in ``source``, relative ones resolved against
    ``package``; ``importlib.import_module("x")`` / ``__import__("x")`` with a literal too.
    With ``names``, ``from m import a`` gives ``m.a`` (``from oval_ros import qos`` is
    ``oval_ros.qos``, a module of its own)."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join([*base, *([node.module] if node.module else [])])
            elif node.module:
                module = node.module
            else:
                continue
            out += ([(node.lineno, f"{module}.{a.name}") for a in node.names] if names
                    else [(node.lineno, module)])
        elif (isinstance(node, ast.Call) and node.args
              and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)
              and ((isinstance(node.func, ast.Attribute) and node.func.attr == "import_module")
                   or (isinstance(node.func, ast.Name) and node.func.id == "__import__"))):
            out.append((node.lineno, node.args[0].value))
    return out


def test_the_scan_finds_what_it_looks_for() -> None:
    source = ("import sim_bridge.world\nfrom sim_bridge import session\nimport numpy\n"
              "from rclpy.node import Node\nfrom ..x import y\n"
              "importlib.import_module('sim_bridge.node')\n")
    found = imported_modules(source, "oval_ros.navigation")
    assert [m for _, m in found if is_simulator(m)] == ["sim_bridge.world", "sim_bridge",
                                                        "sim_bridge.node"]
    assert [m for _, m in found if is_ros(m)] == ["rclpy.node"]
    assert (5, "oval_ros.x") in found
    assert is_ros("nav_msgs.msg") and is_ros("std_srvs.srv") and not is_ros("numpy")


# -- layers -----------------------------------------------------------------------------
# Each layer by the module prefixes it owns (a module belongs to its longest prefix) and the
# layers it may import; ROS marks the layers that may import ROS itself.
LAYERS: dict[str, tuple[str, ...]] = {
    "core": ("oval_ros", "oval_ros.actions", "oval_ros.base", "oval_ros.detections",
             "oval_ros.files", "oval_ros.geometry", "oval_ros.goals", "oval_ros.localisation",
             "oval_ros.mapping", "oval_ros.memory", "oval_ros.navigation",
             "oval_ros.perception", "oval_ros.robot", "oval_ros.stamp_guard", "oval_ros.sync"),
    "ros helpers": ("oval_ros.node_kit", "oval_ros.ros_convert", "oval_ros.qos"),
    "node adapters": ("oval_ros.nodes",),
    "simulator": ("sim_bridge",),
    "evaluators": ("oval_ros.benchmark", "oval_ros.mission", "oval_ros.entry"),
    "test tooling": ("oval_testing", "benchmarks"),
}
MAY_IMPORT: dict[str, set[str]] = {
    "core": {"core"},
    "ros helpers": {"core", "ros helpers"},
    "node adapters": {"core", "ros helpers", "node adapters"},
    "simulator": {"core", "ros helpers", "simulator"},
    "evaluators": {"core", "ros helpers", "node adapters", "simulator", "evaluators"},
    "test tooling": set(LAYERS),
}
ROS_LAYERS = set(LAYERS) - {"core"}
SOURCE_DIRS = ("oval_ros", "sim_bridge", "oval_testing", "benchmarks")


def layer_of(module: str) -> str | None:
    """The layer owning ``module`` (or an attribute path inside it); None: not ours."""
    owners = [(len(prefix), layer) for layer, prefixes in LAYERS.items() for prefix in prefixes
              if module == prefix or module.startswith(prefix + ".")]
    return max(owners)[1] if owners else None


def module_name(path: str) -> str:
    """``oval_ros/mapping/grid.py`` -> ``oval_ros.mapping.grid`` (a package is its __init__)."""
    parts = path.removesuffix(".py").split("/")
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def layer_violations(sources: dict[str, str]) -> list[str]:
    """``file:line: module (layer -> layer)`` for each import a file's layer may not make."""
    found = []
    for path, source in sorted(sources.items()):
        name = module_name(path)
        own = layer_of(name)
        assert own is not None, f"{path} is in no layer: add it to LAYERS"
        package = name if path.endswith("__init__.py") else name.rpartition(".")[0]
        for line, module in imported_modules(source, package, names=True):
            target = layer_of(module)
            if target is not None and target not in MAY_IMPORT[own]:
                found.append(f"{path}:{line}: {module} ({own} -> {target})")
            elif is_ros(module) and own not in ROS_LAYERS:
                found.append(f"{path}:{line}: {module} ({own} -> ROS)")
    return found


def tree_sources() -> dict[str, str]:
    return {str(p.relative_to(ROOT)): p.read_text() for d in SOURCE_DIRS
            for p in sorted((ROOT / d).rglob("*.py"))}


def test_the_layer_scan_refuses_an_upward_import() -> None:
    """Each kind of violation is seen (so that the test below can fail)."""
    bad = {
        "sim_bridge/node.py": "from oval_ros.nodes.mapping_node import MappingNode\n",
        "sim_bridge/x.py": "from oval_ros.mission import graph\n",
        "oval_ros/mapping/x.py": "from oval_ros import qos\nimport sim_bridge.world\n",
        "oval_ros/node_kit/x.py": "from ..nodes import memory_node\n",
        "oval_ros/nodes/x.py": "from sim_bridge.ground_truth import GroundTruth\n",
        "oval_ros/mission/x.py": "import oval_testing.fuzz\n",
        "oval_ros/memory/x.py": "from rclpy.node import Node\n",
    }
    found = layer_violations(bad)
    assert [f.split(": ", 1)[1] for f in found] == [
        "oval_ros.qos (core -> ros helpers)", "sim_bridge.world (core -> simulator)",
        "rclpy.node.Node (core -> ROS)",
        "oval_testing.fuzz (evaluators -> test tooling)",
        "oval_ros.nodes.memory_node (ros helpers -> node adapters)",
        "sim_bridge.ground_truth.GroundTruth (node adapters -> simulator)",
        "oval_ros.nodes.mapping_node.MappingNode (simulator -> node adapters)",
        "oval_ros.mission.graph (simulator -> evaluators)",
    ], found
    fine = {"sim_bridge/node.py": "from oval_ros.node_kit.common import declare\n"
                                  "from oval_ros import qos, ros_convert\n",
            "oval_ros/benchmark/x.py": "from sim_bridge.ground_truth import GroundTruth\n",
            "benchmarks/x.py": "from oval_testing.fuzz import Fuzzer\n"}
    assert layer_violations(fine) == []


def test_every_import_points_down() -> None:
    assert layer_violations(tree_sources()) == []


@pytest.mark.parametrize("layer", ["core", "ros helpers", "node adapters", "simulator",
                                   "evaluators"])
def test_a_layer_loads_nothing_above_it(layer: str) -> None:
    """Every module of the layer imported in a fresh interpreter: no module of a layer it
    may not import got loaded on the way."""
    modules = sorted(module_name(path) for path in tree_sources()
                     if layer_of(module_name(path)) == layer)
    script = ("import importlib, json, sys\n"
              f"for name in {modules!r}:\n"
              "    importlib.import_module(name)\n"
              "print(json.dumps(sorted(sys.modules)))\n")
    out = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    loaded = json.loads(out.stdout.strip().splitlines()[-1])
    assert set(modules) <= set(loaded)
    above = [m for m in loaded if (t := layer_of(m)) is not None and t not in MAY_IMPORT[layer]]
    assert above == []
    if layer not in ROS_LAYERS:
        assert [m for m in loaded if is_ros(m)] == []
