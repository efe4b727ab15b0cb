"""Names that say one thing each, and interface comments that are true.

Every class of the product (oval_ros, sim_bridge) has a name of its own, none of them the
name of a standard-library class it could be mistaken for (``pathlib.Path``); the outcomes
NavigationStatus and FindObject document are exactly the ones the navigation emits.
"""

from __future__ import annotations

import ast
import builtins
import collections.abc
import dataclasses
import enum
import pathlib
import re
import typing
from collections import defaultdict

from conftest import ROOT

from oval_ros.navigation.goal_runner import GoalOutcome

STANDARD = {n for module in (builtins, pathlib, typing, collections.abc, dataclasses, enum)
            for n in dir(module) if n[:1].isupper()}


def classes(sources: dict[str, str]) -> dict[str, list[str]]:
    """Class name -> ``file:line`` of each module-level or nested definition."""
    found: dict[str, list[str]] = defaultdict(list)
    for path, source in sorted(sources.items()):
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, ast.ClassDef):
                found[node.name].append(f"{path}:{node.lineno}")
    return found


def clashes(sources: dict[str, str]) -> dict[str, list[str]]:
    """Names defined twice, or a standard name defined again."""
    return {name: where for name, where in classes(sources).items()
            if len(where) > 1 or name in STANDARD}


def product_sources() -> dict[str, str]:
    return {str(p.relative_to(ROOT)): p.read_text() for d in ("oval_ros", "sim_bridge")
            for p in sorted((ROOT / d).rglob("*.py"))}


def test_the_clash_finder_sees_a_second_name_and_a_shadowed_one() -> None:
    found = clashes({"a.py": "class Action:\n    pass\nclass Path:\n    pass\n",
                     "b.py": "class Action:\n    pass\nclass Fine:\n    pass\n"})
    assert found == {"Action": ["a.py:1", "b.py:1"], "Path": ["a.py:3"]}


def test_every_product_class_has_a_name_of_its_own() -> None:
    assert clashes(product_sources()) == {}


def documented_outcomes(interface: str, field: str) -> set[str]:
    """The quoted values in the comment block right above ``string <field>``."""
    lines = (ROOT / "msg_schemas" / interface).read_text().splitlines()
    at = next(i for i, line in enumerate(lines) if line.strip() == f"string {field}")
    comment: list[str] = []
    for line in reversed(lines[:at]):
        if not line.startswith("#"):
            break
        comment.insert(0, line)
    return set(re.findall(r'"([a-z_]*)"', " ".join(comment)))


def test_navigation_status_documents_the_outcomes_it_carries() -> None:
    assert documented_outcomes("msg/NavigationStatus.msg", "outcome") == (
        {o.value for o in GoalOutcome} | {""})


def test_find_object_documents_the_outcomes_it_ends_with() -> None:
    assert documented_outcomes("action/FindObject.action", "outcome") == (
        {o.value for o in GoalOutcome})
