"""The compared methods as configurations of one system (no separate code paths).

A method is a name plus overrides of :class:`MethodConfig`, addressed by dotted paths
through its nested frozen dataclasses ("system.agent.scoring.use_semantic"). ``system``
is the in-process harness's :class:`SystemConfig`; ``bench`` holds the three switches the
harness has no field for and :mod:`oval_ros.benchmark.episode` applies around it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

from oval_ros.benchmark.inprocess import SystemConfig
from oval_ros.memory.matching import AssociationMode
from oval_ros.navigation.agent import FrontierPolicy

# A closed, COCO-like category list for the GOAT-like baseline (COCO's own names, so
# "couch" not "sofa" and "refrigerator" not "fridge": a closed-set detector's classes).
CLOSED_VOCABULARY: tuple[str, ...] = (
    "chair", "couch", "bed", "toilet", "tv", "dining table", "potted plant", "sink",
    "refrigerator", "oven", "microwave", "book", "vase", "cup", "laptop",
)


@dataclass(frozen=True)
class BenchSwitches:
    """Switches outside the harness's config.

    ``closed_vocabulary``: when set, detections whose normalised label is not exactly one
    of these are dropped before memory and verification (a closed-set detector).
    ``use_synonyms``: False queries memory with the goal alone.
    ``reset_memory_each_goal``: empty the memory (and tried candidates) before every goal
    while the map and tried frontiers carry over (the "memory model ×" ablation).
    """

    closed_vocabulary: tuple[str, ...] | None = None
    use_synonyms: bool = True
    reset_memory_each_goal: bool = False


@dataclass(frozen=True)
class MethodConfig:
    """Everything one method's run is built from."""

    system: SystemConfig = field(default_factory=SystemConfig)
    bench: BenchSwitches = field(default_factory=BenchSwitches)


@dataclass(frozen=True)
class Method:
    """A table row: name, one-line description, overrides of :class:`MethodConfig`."""

    name: str
    description: str
    overrides: Mapping[str, Any]


def get_path(obj: Any, path: str) -> Any:
    """The field at dotted ``path`` of a nested dataclass."""
    for name in path.split("."):
        obj = getattr(obj, name)
    return obj


# The benchmark's base has every component on, so that each ablation switches one off; the
# nodes' defaults (AgentConfig()) leave off what did not pay on two dataset seeds (docs/
# method.md): the method "oval-default" is them.
EVERY_COMPONENT: Mapping[str, Any] = {
    "system.agent.use_verification": True,
    "system.agent.frontier_policy": FrontierPolicy.SCORE,
    "system.agent.verification.min_phi": 0.2,
}

METHODS: dict[str, Method] = {m.name: m for m in (
    Method("oval", "everything on", {}),
    Method("oval-default", "the nodes' defaults: nearest frontier, STOP on arrival", {
        path: get_path(MethodConfig(), path) for path in EVERY_COMPONENT
    }),
    Method("vlfm-like", "map and memory reset at each goal, no o_s", {
        "system.lifelong.reset_between_goals": True,
        "system.agent.scoring.use_semantic": False,
    }),
    Method("goat-like", "memory kept, closed vocabulary, no synonyms", {
        "bench.closed_vocabulary": CLOSED_VOCABULARY,
        "bench.use_synonyms": False,
    }),
    Method("no-verification", "STOP on arrival at a candidate", {
        "system.agent.use_verification": False,
    }),
    Method("no-sighting-gate", "STOP on S alone (the paper's rule), no phi >= 0.2", {
        "system.agent.verification.min_phi": 0.0,
    }),
    Method("paper-memory", "the paper's association (S_m among same-label entries)", {
        "system.memory.association.mode": AssociationMode.PAPER,
    }),
    Method("no-memory", "memory emptied before each goal (map kept)", {
        "bench.reset_memory_each_goal": True,
    }),
    Method("nearest-frontier", "nearest frontier by path instead of the score", {
        "system.agent.frontier_policy": FrontierPolicy.NEAREST,
    }),
    Method("no-distance", "o_d off", {"system.agent.scoring.use_distance": False}),
    Method("no-semantic", "o_s off", {"system.agent.scoring.use_semantic": False}),
    Method("no-footprint", "o_f off", {"system.agent.scoring.use_footprint": False}),
    Method("no-searched-area", "random walk once no frontier and no candidate is left", {
        "system.agent.search_unsearched": False,
    }),
    Method("phi-at-candidate", "verification counts only goal boxes over the candidate", {
        "system.agent.verification.phi_at_candidate": True,
    }),
    Method("approach-evidence", "phi also from the 30 frames before the turn, over the "
           "candidate", {"system.agent.verification.approach_frames": 30}),
    Method("reapproach", "an inconclusive verification is repeated from another side", {
        "system.agent.reapproach_attempts": 1,
    }),
)}


def set_path(obj: Any, path: str, value: Any) -> Any:
    """A copy of a nested frozen dataclass with the field at dotted ``path`` replaced."""
    head, _, rest = path.partition(".")
    if not dataclasses.is_dataclass(obj) or isinstance(obj, type):
        raise ValueError(f"cannot set {path!r} on {type(obj).__name__}")
    names = {f.name for f in dataclasses.fields(obj)}
    if head not in names:
        raise ValueError(f"{type(obj).__name__} has no field {head!r}")
    new = set_path(getattr(obj, head), rest, value) if rest else value
    return dataclasses.replace(obj, **{head: new})


def apply_overrides(base: MethodConfig, overrides: Mapping[str, Any]) -> MethodConfig:
    """``base`` with every override applied (in sorted path order, so order never matters)."""
    config = base
    for path in sorted(overrides):
        config = set_path(config, path, overrides[path])
    return config


def method_config(name: str, base: MethodConfig) -> MethodConfig:
    """The configuration of the named method on top of ``base`` (the run's common settings)."""
    if name not in METHODS:
        raise ValueError(f"unknown method {name!r}; known: {', '.join(METHODS)}")
    return apply_overrides(base, METHODS[name].overrides)


def describe_overrides(overrides: Mapping[str, Any]) -> dict[str, Any]:
    """JSON-ready overrides (enums by value, tuples as lists)."""
    out: dict[str, Any] = {}
    for path, value in sorted(overrides.items()):
        if isinstance(value, Enum):
            value = value.value
        elif isinstance(value, tuple):
            value = list(value)
        out[path] = value
    return out
