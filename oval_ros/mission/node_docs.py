"""Docs generated from the nodes themselves, so they cannot drift from the code.

- ``docs/parameters.md``: one table per node of every declared parameter's descriptor (type,
  default, range, read-only, description).
- ``docs/nodes.md``, between ``<!-- interfaces:begin -->`` and ``<!-- interfaces:end -->``:
  each node's publications, subscriptions, services and clients with their types.
- ``README.md``, between ``<!-- graph:begin -->`` and ``<!-- graph:end -->``: Mermaid
  pictures of the graphs of :mod:`oval_ros.mission.graphs` (topics and services as the nodes,
  started with the graph's files, values and remaps, created them).

Each node class is instantiated in this process, one at a time, on a fresh default context
with discovery off (``ROS_AUTOMATIC_DISCOVERY_RANGE=OFF``: no other process sees it) and the
arguments ``ros2 run``/``ros2 launch`` would give it; nothing spins. The defaults are the values
the code declares (recorded as it declares them), not overrides: the generator only overrides
what would touch the machine (sim_bridge builds no world, the detection server binds a free
port). ``python -m oval_ros.mission.node_docs`` writes the files; ``--check`` exits 1 when a
committed one differs (``test/test_node_docs.py``). Both run from the repository root.
"""

from __future__ import annotations

import ast
import importlib
import os
import re
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

# Run from the repository root (the installed copy of this module has no docs beside it).
ROOT = Path.cwd()
CONFIG = ROOT / "config"
PARAMETERS_MD = ROOT / "docs" / "parameters.md"
NODES_MD = ROOT / "docs" / "nodes.md"
README = ROOT / "README.md"
# The node executables documented, in the order of the docs.
NODES = ("sim_bridge", "auto_labeller", "mapping", "memory", "navigation", "base_controller",
         "detector", "camera_pose", "sim_detection_server")
# Overrides that keep a documented node off the machine's resources; never shown as defaults.
SAFE: dict[str, dict[str, Any]] = {"sim_bridge": {"load_on_start": False},
                                   "sim_detection_server": {"port": 0}}
# What every rclpy node declares or publishes by itself: not the package's.
ROS_OWN_PARAMETERS = {"use_sim_time", "start_type_description_service"}
ROS_OWN_TOPICS = {"/parameter_events", "/rosout", "/clock"}
ROS_OWN_SERVICES = {"describe_parameters", "get_parameter_types", "get_parameters",
                    "list_parameters", "set_parameters", "set_parameters_atomically",
                    "get_type_description"}
TYPE_NAMES = {1: "bool", 2: "integer", 3: "double", 4: "string", 5: "byte[]", 6: "bool[]",
              7: "integer[]", 8: "double[]", 9: "string[]"}


@dataclass(frozen=True)
class ParameterDoc:
    """One declared parameter as its descriptor says."""

    name: str
    type: str
    default: Any
    range: str
    read_only: bool
    description: str


@dataclass
class NodeFacts:
    """What one node declared and created, topic and service names fully resolved."""

    name: str
    parameters: list[ParameterDoc] = field(default_factory=list)
    publishes: dict[str, str] = field(default_factory=dict)
    subscribes: dict[str, str] = field(default_factory=dict)
    services: dict[str, str] = field(default_factory=dict)
    clients: dict[str, str] = field(default_factory=dict)
    actions: dict[str, str] = field(default_factory=dict)


def node_modules() -> dict[str, str]:
    """Executable -> module of its Node class, read from ``oval_ros/entry.py``'s
    ``name = _node("module")`` lines (the console scripts setup.py installs)."""
    tree = ast.parse((ROOT / "oval_ros" / "entry.py").read_text(encoding="utf-8"))
    found: dict[str, str] = {}
    for stmt in tree.body:
        if (isinstance(stmt, ast.Assign) and isinstance(stmt.value, ast.Call)
                and isinstance(stmt.value.func, ast.Name) and stmt.value.func.id == "_node"
                and isinstance(stmt.targets[0], ast.Name)
                and isinstance(arg := stmt.value.args[0], ast.Constant)):
            found[stmt.targets[0].id] = str(arg.value)
    return found


def _type_name(cls: Any) -> str:
    """``pkg/msg/Name`` of a generated message, service or action class."""
    package = cls.__module__.split(".")[0]
    kind = cls.__module__.split(".")[1].lstrip("_")
    return f"{package}/{kind}/{cls.__name__}"


def _format_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_format_value(v) for v in value) + "]"
    return repr(value)


def _format_range(descriptor: Any) -> str:
    for ranges in (descriptor.integer_range, descriptor.floating_point_range):
        if ranges:
            r = ranges[0]
            return f"{_format_value(r.from_value)} .. {_format_value(r.to_value)}"
    return ""


def _recording(cls: Any) -> tuple[Any, dict[str, Any]]:
    """A subclass of node class ``cls`` that records each declared default before rclpy
    applies the overrides (rclpy's declare_parameter goes through declare_parameters)."""
    from rclpy.parameter import Parameter

    defaults: dict[str, Any] = {}

    def declare_parameters(self: Any, namespace: str, parameters: list[tuple[Any, ...]],
                           ignore_override: bool = False) -> Any:
        for entry in parameters:
            if len(entry) > 1 and not isinstance(entry[1], Parameter.Type):
                defaults[f"{namespace}.{entry[0]}" if namespace else entry[0]] = entry[1]
        return cls.declare_parameters(self, namespace, parameters, ignore_override)

    return type(cls.__name__, (cls,), {"declare_parameters": declare_parameters}), defaults


def _node_class(module: str) -> Any:
    from rclpy.node import Node

    loaded = importlib.import_module(module)
    classes = [c for c in vars(loaded).values() if isinstance(c, type)
               and issubclass(c, Node) and c.__module__ == loaded.__name__]
    if len(classes) != 1:
        raise RuntimeError(f"{module}: expected one Node subclass, found {classes}")
    return classes[0]


def _action_servers(node: Any, deadline_s: float = 2.0) -> dict[str, str]:
    """The node's action servers, from its own graph (local entities appear at once, but
    through the graph cache: poll briefly)."""
    from rclpy.action import get_action_server_names_and_types_by_node

    has_server = any(type(w).__name__ == "ActionServer" for w in node.waitables)
    end = time.monotonic() + deadline_s
    while True:
        found = get_action_server_names_and_types_by_node(node, node.get_name(),
                                                          node.get_namespace())
        if found or not has_server or time.monotonic() > end:
            return {name: types[0] for name, types in found}
        time.sleep(0.02)


def introspect(executable: str, ros_args: Sequence[str]) -> NodeFacts:
    """Instantiate ``executable``'s node with ``ros_args`` (after ``--ros-args``) plus the
    SAFE overrides, read what it declared and created, destroy it."""
    import rclpy

    cls, defaults = _recording(_node_class(node_modules()[executable]))
    safe: list[str] = []
    if executable in SAFE:
        # Last and for this node by its full name, so no file of the graph overrides it.
        path = Path(tempfile.mkdtemp(prefix="oval_node_docs_")) / "safe.yaml"
        path.write_text(yaml.safe_dump({f"/{executable}": {"ros__parameters":
                                                           SAFE[executable]}}))
        safe = ["--params-file", str(path)]
    rclpy.init(args=[executable, "--ros-args", *ros_args, *safe])
    try:
        node = cls()
        try:
            facts = NodeFacts(node.get_name())
            # In declaration order: related parameters stay together.
            names = [n for n in node._parameters if n not in ROS_OWN_PARAMETERS]
            for name, descriptor in zip(names, node.describe_parameters(names), strict=True):
                facts.parameters.append(ParameterDoc(
                    name, TYPE_NAMES.get(descriptor.type, str(descriptor.type)),
                    defaults.get(name, node.get_parameter(name).value),
                    _format_range(descriptor), descriptor.read_only,
                    " ".join(descriptor.description.split())))
            facts.publishes = {p.topic_name: _type_name(p.msg_type) for p in node.publishers
                               if p.topic_name not in ROS_OWN_TOPICS}
            facts.subscribes = {s.topic_name: _type_name(s.msg_type)
                                for s in node.subscriptions
                                if s.topic_name not in ROS_OWN_TOPICS}
            facts.services = {node.resolve_service_name(s.srv_name): _type_name(s.srv_type)
                              for s in node.services
                              if s.srv_name.rsplit("/", 1)[-1] not in ROS_OWN_SERVICES}
            facts.clients = {node.resolve_service_name(c.srv_name): _type_name(c.srv_type)
                             for c in node.clients}
            facts.actions = _action_servers(node)
            return facts
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown()


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def render_parameters(facts: dict[str, NodeFacts]) -> str:
    """docs/parameters.md: one table per node."""
    out = ["# Parameters (generated)", "",
           "Generated from the parameters each node declares (name, type, default, range, "
           "read-only, description of its descriptor) by `python -m "
           "oval_ros.mission.node_docs`; `test/test_node_docs.py` fails when this file "
           "differs from the code. Do not edit: change the declaration and regenerate.", "",
           "Defaults are the code's; every node's `config/<node>.yaml` ships its own ones "
           "with the same values (`test/test_node_parameters.py`). `robot.*` and the shared "
           "memory/navigation rule are declared in one place for every node that reads them "
           "(set them once in a `/**:` section, as `config/real_robot.yaml` does). "
           "rclpy's own `use_sim_time` is left out.", ""]
    out += [f"- [`{name}`](#{name})" for name in facts] + [""]
    for name, node in facts.items():
        out += [f"## {name}", "", "| parameter | type | default | range | read-only | "
                "description |", "|---|---|---|---|---|---|"]
        for p in node.parameters:
            out.append(f"| `{p.name}` | {p.type} | `{_cell(_format_value(p.default))}` | "
                       f"{p.range} | {'yes' if p.read_only else ''} | "
                       f"{_cell(p.description)} |")
        out.append("")
    return "\n".join(out)


def _interface_rows(kind: str, items: dict[str, str]) -> list[str]:
    return [f"| {kind} | `{name}` | `{kind_type}` |" for name, kind_type in sorted(items.items())]


def render_interfaces(facts: dict[str, NodeFacts]) -> str:
    """The generated part of docs/nodes.md: every node's interfaces."""
    out: list[str] = []
    for title, node in facts.items():
        out += [f"### {title}", "", "| | name | type |", "|---|---|---|",
                *_interface_rows("publishes", node.publishes),
                *_interface_rows("subscribes", node.subscribes),
                *_interface_rows("service", node.services),
                *_interface_rows("action", node.actions),
                *_interface_rows("client of", node.clients), ""]
    return "\n".join(out)


def render_mermaid(facts: Sequence[NodeFacts]) -> str:
    """A Mermaid flowchart of one graph, one line per topic a node of the graph subscribes:
    publishers --> topic --> subscribers (a topic no node of the graph publishes is grey: a
    driver's or localiser's), and a dotted arrow per service one node calls on another."""
    published = {t for f in facts for t in f.publishes}
    topics = sorted({t for f in facts for t in f.subscribes})
    out = ["```mermaid", "flowchart LR"]
    for k, topic in enumerate(topics):
        sources = " & ".join(f.name for f in facts if topic in f.publishes)
        readers = " & ".join(f.name for f in facts if topic in f.subscribes)
        style = "topic" if topic in published else "external"
        line = f'  t{k}("{topic}"):::{style} --> {readers}'
        out.append(f"  {sources} --> {line.strip()}" if sources else line)
    servers = {s: f.name for f in facts for s in f.services}
    out += [f'  {f.name} -. "{s}" .-> {servers[s]}' for f in facts for s in sorted(f.clients)
            if s in servers]
    out += ["  classDef topic fill:#eef5ff,stroke:#6b8fc7",
            "  classDef external fill:#eeeeee,stroke:#888888", "```"]
    return "\n".join(out)


@dataclass(frozen=True)
class Graph:
    """A graph of :mod:`oval_ros.mission.graphs` as drawn in README.md."""

    title: str
    launch_file: str
    specs: Callable[[], list[Any]]


def graphs() -> list[Graph]:
    from oval_ros.mission.graphs import real_robot_graph, rehearsal_graph, simulated_graph

    return [Graph("The simulated graph (`oval_mission`, the benchmark's graph)",
                  "oval_sim.launch.py", simulated_graph),
            Graph("The real robot's graph (TurtleBot 4 remaps; a model server answers the "
                  "detector)", "oval_real_robot.launch.py", real_robot_graph),
            Graph("The rehearsal (`oval_mission --rehearsal`: the real robot's graph on the "
                  "simulated base)", "oval_rehearsal.launch.py", rehearsal_graph)]


def render_graphs(drawn: list[tuple[Graph, list[NodeFacts]]]) -> str:
    out: list[str] = []
    for graph, facts in drawn:
        out += [f"**{graph.title}**, `launch/{graph.launch_file}`:", "",
                render_mermaid(facts), ""]
    out.append("Boxes are processes, rounded boxes topics (grey: published outside the graph, "
               "by the robot's drivers and localiser), dotted arrows service calls; "
               "`/clock`, `/tf`, markers and topics no node of the graph reads are left out. "
               "Generated from `oval_ros/mission/graphs.py` and the nodes' own publishers "
               "and subscriptions (`python -m oval_ros.mission.node_docs`).")
    return "\n".join(out)


def replace_between(text: str, marker: str, body: str) -> str:
    """``text`` with the part between ``<!-- marker:begin -->`` and ``<!-- marker:end -->``
    replaced by ``body``."""
    pattern = re.compile(rf"(<!-- {marker}:begin -->\n).*?(<!-- {marker}:end -->)", re.DOTALL)
    if not pattern.search(text):
        raise ValueError(f"no <!-- {marker}:begin/end --> markers")
    return pattern.sub(lambda m: m.group(1) + body.rstrip("\n") + "\n" + m.group(2), text)


def generate() -> dict[Path, str]:
    """The generated files' contents: path -> text."""
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "OFF"
    home = tempfile.mkdtemp(prefix="oval_node_docs_")
    os.environ["ROS_HOME"] = home
    os.environ["ROS_LOG_DIR"] = os.path.join(home, "log")
    own = {name: introspect(name, ["--params-file", str(CONFIG / f"{name}.yaml")])
           for name in NODES}
    drawn = [(g, [introspect(s.executable, s.ros_args(CONFIG)) for s in g.specs()])
             for g in graphs()]
    rehearsal_bridge = next(f for g, fs in drawn for f in fs
                            if g.launch_file == "oval_rehearsal.launch.py"
                            and f.name == "sim_bridge")
    interfaces = {**own, "sim_bridge in the rehearsal (`config/rehearsal.yaml`: mode cmd_vel, "
                  "outputs drivers)": rehearsal_bridge}
    return {
        PARAMETERS_MD: render_parameters(own),
        NODES_MD: replace_between(NODES_MD.read_text(encoding="utf-8"), "interfaces",
                                  render_interfaces(interfaces)),
        README: replace_between(README.read_text(encoding="utf-8"), "graph",
                                render_graphs(drawn)),
    }


def main(argv: list[str] | None = None) -> int:
    """Write the generated docs, or with ``--check`` report those that differ (exit 1)."""
    args = sys.argv[1:] if argv is None else argv
    stale = []
    for path, text in generate().items():
        current = path.read_text(encoding="utf-8") if path.exists() else ""
        if current == text:
            continue
        stale.append(path)
        if "--check" not in args:
            path.write_text(text, encoding="utf-8")
            print(f"wrote {path.relative_to(ROOT)}")
    if "--check" in args and stale:
        for path in stale:
            print(f"{path.relative_to(ROOT)} differs from the nodes: run "
                  "`python -m oval_ros.mission.node_docs`")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
