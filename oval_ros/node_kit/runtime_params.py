"""Parameters that mean what they say: each applies at runtime or is read-only, with why.

One mechanism for every node. :func:`fixed` declares a read-only parameter whose
description ends with the reason ("read-only: sizes the grid at start"). A
:class:`RuntimeParameters` table declares the writable ones (the description ends with when
a change takes effect: "runtime: applies at once", "... from the next frame") and binds
groups of them to a ``build`` (values -> the object they configure; ValueError or TypeError
refuses the change with its message as the reason) and an ``apply`` (installs it). A set
request is checked by rclpy against the descriptors first (read-only, type, range), then
every binding it touches is built from the current values with the request's on top; only
when all build does any apply, so a refused request changes nothing. :meth:`seal` makes a
node fail at start if it declared a writable parameter that nothing applies;
:func:`check_declared` does the same for a node whose parameters are all read-only.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from oval_ros.node_kit.common import declare

T = TypeVar("T")

READ_ONLY = "read-only: "
RUNTIME = "runtime: "
AT_ONCE = "applies at once"
# rclpy's own parameter: the node's clock follows /clock once it is true.
ROS_OWN = frozenset({"use_sim_time"})
# Reasons many nodes give.
QOS_FIXED = "QoS is fixed when the subscriptions are made"
SHARED_FRAMES = "the frames every node of the graph shares; set them for all in one file"


def fixed(node: Node, name: str, default: Any, description: str, reason: str,
          low: float | None = None, high: float | None = None) -> Any:
    """Declare a read-only parameter; ``reason`` says why a restart is the honest way."""
    return declare(node, name, default, f"{description}; {READ_ONLY}{reason}", low, high,
                   read_only=True)


def check_declared(node: Node, bound: Iterable[str] = (),
                   unbound: Iterable[str] = ()) -> None:
    """Fail (at start) unless every parameter of ``node`` is read-only, in ``bound`` or
    rclpy's own; ``unbound``: writable ones declared but bound to nothing."""
    runtime = set(bound)
    names = node.list_parameters([], 0).names
    loose = {n for n, d in zip(names, node.describe_parameters(names), strict=True)
             if not d.read_only and n not in runtime and n not in ROS_OWN}
    if loose or set(unbound):
        raise RuntimeError(f"{node.get_name()}: writable parameters that nothing applies: "
                           f"{sorted(loose | set(unbound))}")


@dataclass(frozen=True)
class _Binding:
    names: frozenset[str]
    build: Callable[[Mapping[str, Any]], Any]
    apply: Callable[[Any], None]


class RuntimeParameters:
    """A node's writable parameters: declared here, each bound to what it configures."""

    def __init__(self, node: Node) -> None:
        self._node = node
        self.values: dict[str, Any] = {}
        self._when: dict[str, str] = {}
        self._bindings: list[_Binding] = []
        node.add_on_set_parameters_callback(self._on_set)

    def declare(self, name: str, default: Any, description: str, low: float | None = None,
                high: float | None = None, when: str = AT_ONCE) -> Any:
        """Declare a writable parameter (bind it before :meth:`seal`); returns its value."""
        value = declare(self._node, name, default, f"{description}; {RUNTIME}{when}",
                        low, high)
        self.values[name], self._when[name] = value, when
        return value

    def bind(self, names: Iterable[str], build: Callable[[Mapping[str, Any]], T],
             apply: Callable[[T], None]) -> T:
        """Bind declared ``names``: a change of any rebuilds with ``build`` and installs
        with ``apply``. Returns what the start values build (a bad one fails the start)."""
        group = frozenset(names)
        unknown = group - set(self.values)
        if unknown:
            raise KeyError(f"bind before declare: {sorted(unknown)}")
        self._bindings.append(_Binding(group, build, apply))
        return build(self.values)

    def seal(self) -> None:
        """Fail unless every declared parameter is read-only, bound here, or rclpy's own."""
        bound: set[str] = set().union(*(b.names for b in self._bindings))
        check_declared(self._node, bound, set(self.values) - bound)

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        # Called for declarations too (rclpy): names not bound yet are not ours.
        ours = {p.name: p.value for p in params if p.name in self.values}
        touched = [b for b in self._bindings if b.names & ours.keys()]
        if not touched:
            return SetParametersResult(successful=True)
        values = {**self.values, **ours}
        built = []
        for binding in touched:
            try:
                built.append(binding.build(values))
            except (ValueError, TypeError) as err:
                names = sorted(binding.names & ours.keys())
                reason = f"refused {names}: {err}"
                self._node.get_logger().warn(reason)
                return SetParametersResult(successful=False, reason=reason)
        for binding, obj in zip(touched, built, strict=True):
            binding.apply(obj)
        self.values = values
        when = "; ".join(f"{n} {self._when[n]}" for n in sorted(ours))
        self._node.get_logger().info(f"parameters set: {when}")
        return SetParametersResult(successful=True)
