"""Ctrl-C at any moment ends a node with exit 0 and no traceback (run_node and
oval_ros.entry): a short SIGINT storm over every node executable, a node that inherited
SIGINT ignored, a CLI interrupted during its imports."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

from conftest import Probe, executable
from oval_interfaces.srv import QueryMemory

from oval_testing.sigint_storm import NODES, run_storm

ROUNDS = 6  # 36 interruptions, about 30 s; benchmarks/sigint_storm.py runs 100 per node


def test_a_sigint_storm_ends_every_node_cleanly(tmp_path: Path) -> None:
    # From 0.3 s to 4 s: imports, construction, idle and mid-callback spinning. Earlier is
    # the interpreter's own start-up (site's .pth imports) before oval_ros.entry's handler:
    # ~45 ms on an idle machine, but one navigation of 36 was still there at 0.12 s with six
    # starting at once on 2 cores.
    report = run_storm(ROUNDS, seed=11, window=(0.3, 4.0), log_dir=tmp_path)
    print("\n" + report.table())
    assert len(report.outcomes) == ROUNDS * len(NODES)
    failures = report.failures()
    details = "\n".join(
        f"{o.node} at {o.delay:.2f} s: exit {o.code}, last Twist {o.last_twist}\n"
        + (o.log.read_text(errors="replace")[-2000:] if o.log else "") for o in failures)
    assert not failures, details
    # Whether a base_controller run was interrupted mid-action depends on how fast it starts
    # on a loaded machine (none of 6 did once in a fresh clone's suite): the table says; the
    # deterministic mid-action case is test_base_controller_node's
    # test_shutdown_mid_action_sends_zero_twist (SIGINT while a Twist is non-zero).


def _ignoring_sigint() -> None:  # in the child before exec: what `cmd &` in a script does
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def test_a_node_that_inherited_sigint_ignored_still_stops_on_it(
    tmp_path: Path, probe: Probe
) -> None:
    log = tmp_path / "memory.log"
    with log.open("wb") as sink:
        proc = subprocess.Popen([executable("memory"), "--ros-args", "-p",
                                 f"db_path:={tmp_path / 'm.sqlite'}"], stdout=sink,
                                stderr=subprocess.STDOUT, preexec_fn=_ignoring_sigint)
    try:
        client = probe.node.create_client(QueryMemory, "memory/query")
        assert probe.wait(client.service_is_ready, 60), log.read_text()  # it spins
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0, log.read_text()
        assert "Traceback" not in log.read_text()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_a_cli_interrupted_during_its_imports_exits_130_quietly(tmp_path: Path) -> None:
    out = tmp_path / "oval_goal.log"
    with out.open("wb") as sink:
        proc = subprocess.Popen([executable("oval_goal"), "the red cup"], stdout=sink,
                                stderr=subprocess.STDOUT)
    time.sleep(0.15)  # the moment of the Ctrl-C: the interpreter is up, rclpy not imported
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=20) == 130, out.read_text()
    assert "Traceback" not in out.read_text()


def test_every_console_script_enters_through_the_light_entry_module() -> None:
    # Loading every entry point resolves each executable's function in oval_ros.entry.
    code = ("import sys; from importlib.metadata import distribution as d; "
            "[e.load() for e in d('oval_ros').entry_points if e.group == 'console_scripts']; "
            "print(sorted(m for m in ('rclpy', 'numpy', 'scipy') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "[]"
