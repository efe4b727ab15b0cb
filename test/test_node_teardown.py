"""A node whose ROS teardown hangs still exits after Ctrl-C (run_node's two watchdogs)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import teardown_cut, wait_until

# A node as the package's nodes run, whose destroy_node blocks like a DDS teardown hang:
# HANG is time.sleep (the GIL stays free) or libc's sleep through ctypes.PyDLL, which holds
# the GIL the way a call stuck inside rmw does.
SCRIPT = """
import ctypes, sys, time
from rclpy.node import Node
from oval_ros.node_kit.common import run_node

class Stuck(Node):
    def __init__(self):
        super().__init__("stuck")
        print("ready", flush=True)

    def destroy_node(self):
        if sys.argv[1] == "gil":
            ctypes.PyDLL(None).sleep(120)
        time.sleep(120)

run_node(Stuck)
"""


@pytest.mark.parametrize(("hang", "code", "says"), [
    ("free", 0, "teardown still running"),  # the Python timer, after 5 s
    ("gil", 1, teardown_cut()),  # faulthandler's traceback, after 7 s
])
def test_a_hanging_teardown_does_not_keep_the_process(
    tmp_path: Path, hang: str, code: int, says: str
) -> None:
    out = tmp_path / "out.log"
    with out.open("wb") as sink:
        proc = subprocess.Popen([sys.executable, "-c", SCRIPT, hang], stdout=sink,
                                stderr=subprocess.STDOUT, env=os.environ.copy())
    try:
        assert wait_until(lambda: "ready" in out.read_text(), 60, lambda: time.sleep(0.05))
        proc.send_signal(signal.SIGINT)
        interrupted = time.monotonic()
        assert proc.wait(timeout=30) == code, out.read_text()
        assert time.monotonic() - interrupted < 20  # the watchdog's 5-7 s, not 120 s
        assert says in out.read_text()
        if hang == "gil":
            assert "in destroy_node" in out.read_text()  # where it hung
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
