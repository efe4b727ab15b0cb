"""The main job as a user runs it: a report folder, and a clean stop on Ctrl-C."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from conftest import executable


def mission(out: Path, *args: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [executable("oval_mission"), "--out", str(out), "--resolution", "160x120",
         "--domain-id", os.environ["ROS_DOMAIN_ID"], *args],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def test_mission_writes_a_report(tmp_path: Path) -> None:
    proc = mission(tmp_path / "report", "--goals", "sofa,cup", "--max-steps", "300")
    out, _ = proc.communicate(timeout=600)
    assert proc.returncode == 0, out
    assert "totals: 2 goals" in out and "SPL=" in out
    report = tmp_path / "report"
    summary = json.loads((report / "summary.json").read_text())
    assert [g["goal"] for g in summary["goals"]] == ["sofa", "cup"]
    for goal in summary["goals"]:
        assert (report / goal["picture"]).stat().st_size > 1000
        assert 0.0 <= goal["spl"] <= 1.0 and goal["steps"] > 0
    assert isinstance(json.loads((report / "memory.json").read_text()), list)
    assert "nodes stopped" in (report / "mission.log").read_text()
    assert {p.stem for p in (report / "logs").glob("*.log")} == {
        "sim_bridge", "auto_labeller", "mapping", "memory", "navigation"}


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_or_sigterm_stops_every_process(tmp_path: Path, signum: int) -> None:
    """Ctrl-C, or a supervisor's (or `timeout`'s) SIGTERM, stops every node of the graph."""
    proc = mission(tmp_path / "report", "--goals", "bathtub,toilet")
    sim_log = tmp_path / "report" / "logs" / "sim_bridge.log"

    def sim_is_up() -> bool:
        return sim_log.exists() and "sim_bridge ready" in sim_log.read_text()
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not sim_is_up():
        time.sleep(0.1)  # a poll inside the deadline loop
    assert sim_is_up()
    children = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True,
                              text=True).stdout.split()
    assert len(children) >= 5, children  # the graph's nodes
    proc.send_signal(signum)  # while the graph is starting or the first goal runs
    out, _ = proc.communicate(timeout=180)  # a bound on a hang, not a speed requirement
    assert proc.returncode == 130, out
    assert "nodes stopped" in out
    left = [pid for pid in children if Path(f"/proc/{pid}").exists()
            and "zombie" not in Path(f"/proc/{pid}/status").read_text().lower()]
    assert not left, f"nodes left behind: {left}"
    stray = subprocess.run(["pgrep", "-f", str(tmp_path)], capture_output=True, text=True)
    assert stray.stdout.strip() == "", f"processes left behind: {stray.stdout}"
