"""A node whose ROS teardown hangs still exits after Ctrl-C (run_node's watchdog)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from conftest import wait_until

# A node as the package's nodes run, whose destroy_node blocks like a DDS teardown hang.
SCRIPT = """
import time
from rclpy.node import Node
from oval_ros.nodes.common import run_node

class Stuck(Node):
    def __init__(self):
        super().__init__("stuck")
        print("ready", flush=True)

    def destroy_node(self):
        time.sleep(120)

run_node(Stuck)
"""


def test_a_hanging_teardown_does_not_keep_the_process(tmp_path: Path) -> None:
    out = tmp_path / "out.log"
    with out.open("wb") as sink:
        proc = subprocess.Popen([sys.executable, "-c", SCRIPT], stdout=sink,
                                stderr=subprocess.STDOUT, env=os.environ.copy())
    try:
        assert wait_until(lambda: "ready" in out.read_text(), 60, lambda: time.sleep(0.05))
        proc.send_signal(signal.SIGINT)
        interrupted = time.monotonic()
        assert proc.wait(timeout=30) == 0
        assert time.monotonic() - interrupted < 20  # the watchdog's 5 s, not the 120 s sleep
        assert "teardown still running" in out.read_text()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
