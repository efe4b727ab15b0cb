"""Test tooling stays out of the product: oval_testing is never installed, and the
benchmarks that use it find it themselves (from any directory, no PYTHONPATH)."""

from __future__ import annotations

import os
import subprocess
import sys
from importlib.metadata import distribution

import pytest
from conftest import ROOT

TOOLING = ROOT / "oval_testing"


def test_the_installed_package_holds_no_test_tooling() -> None:
    installed = [str(f) for f in distribution("oval_ros").files or []]
    # The product is there, the ROS helpers included (a package, not a namespace: find_packages
    # skips a folder without __init__.py).
    assert {"oval_ros/nodes/mapping_node.py", "oval_ros/node_kit/common.py"} <= set(installed)
    tooling = sorted(p.name for p in TOOLING.glob("*.py") if p.name != "__init__.py")
    assert tooling, "oval_testing holds the tooling"
    assert [f for f in installed if f.startswith("oval_testing/")] == []
    # Nor under its old homes (a module moved out but left installed by a stale build).
    assert [f for f in installed if f.rpartition("/")[2] in tooling] == []


def test_outside_the_repository_the_tooling_is_not_importable() -> None:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run(
        [sys.executable, "-c", "import importlib.util as u; print(u.find_spec('oval_testing'))"],
        cwd="/", env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "None"


@pytest.mark.parametrize("script", ["fuzz_nodes.py", "sigint_storm.py", "flood_mapping.py"])
def test_a_benchmark_finds_the_tooling_itself(script: str) -> None:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), "--help"],
                         cwd="/", env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "usage" in out.stdout.lower()
