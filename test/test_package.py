"""The install looks like a ROS package: ament index, ros2-run executables, colcon build."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from importlib.metadata import distribution
from pathlib import Path

import pytest
from conftest import ROOT, Probe, Processes, clean_exit, executable

NODES = {
    "sim_bridge": "sim_bridge",
    "auto_labeller": "auto_labeller",
    "sim_detection_server": "sim_detection_server",
    "mapping": "mapping",
    "memory": "memory",
    "navigation": "navigation",
    "base_controller": "base_controller",
    "camera_pose": "camera_pose",
    "detector": "detector",
}
TOOLS = ["oval_mission", "oval_benchmark", "oval_goal"]


def console_scripts() -> list[str]:
    return sorted(
        e.name for e in distribution("oval_ros").entry_points if e.group == "console_scripts"
    )


def test_ament_index_resolves_both_packages() -> None:
    from ament_index_python.packages import get_package_prefix, get_package_share_directory

    for pkg in ("oval_ros", "oval_interfaces"):
        assert Path(get_package_prefix(pkg)).resolve() == Path(sys.prefix).resolve()
    share = Path(get_package_share_directory("oval_ros"))
    assert (share / "package.xml").is_file()
    assert sorted(p.name for p in (share / "config").glob("*.yaml")) == sorted(
        p.name for p in (ROOT / "config").glob("*.yaml")
    )


def test_every_executable_is_where_ros2_run_looks() -> None:
    assert sorted([*NODES, *TOOLS]) == console_scripts()
    for name in console_scripts():
        assert os.access(executable(name), os.X_OK), name


@pytest.mark.parametrize("name", TOOLS)
def test_tools_answer_help(name: str) -> None:
    out = subprocess.run([executable(name), "--help"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "usage" in out.stdout.lower()


@pytest.mark.parametrize("name", sorted(NODES))
def test_nodes_start_and_stop_cleanly(name: str, processes: Processes, probe: Probe) -> None:
    processes.start([executable(name)], name)
    assert probe.wait(lambda: NODES[name] in probe.node.get_node_names(), 30), (
        processes.log_text(name)
    )
    codes = processes.stop_all()
    assert clean_exit(codes[name], processes.log_text(name)), processes.log_text(name)


def test_colcon_builds_both_packages(tmp_path: Path) -> None:
    colcon = shutil.which("colcon") or str(Path(sys.prefix) / "bin" / "colcon")
    if not Path(colcon).exists():
        pytest.skip("colcon is not installed (pip install colcon-common-extensions)")
    env = dict(os.environ, AMENT_PREFIX_PATH=sys.prefix, CMAKE_PREFIX_PATH=sys.prefix)
    cmd = [
        colcon, "--log-base", str(tmp_path / "log"), "build",
        "--base-paths", str(ROOT), str(ROOT / "msg_schemas"),
        "--build-base", str(tmp_path / "build"), "--install-base", str(tmp_path / "install"),
        "--cmake-args", "-DBUILD_TESTING=OFF",
        f"-DCMAKE_PROJECT_INCLUDE={ROOT / 'cmake' / 'drop_missing_include_dirs.cmake'}",
        f"-DPython3_EXECUTABLE={sys.executable}",
    ]
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "Summary: 2 packages finished" in out.stdout
    install = tmp_path / "install"
    assert (install / "oval_interfaces" / "share" / "oval_interfaces" / "package.xml").is_file()
    for name in console_scripts():
        assert (install / "oval_ros" / "lib" / "oval_ros" / name).is_file(), name
