"""benchmarks/bench_system.py: its CDR reading, and one tiny run of both harnesses (the graph
twice: lightly probed for the timing, every topic probed for the hops)."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path
from types import ModuleType

from oval_interfaces.msg import Detection, Detections, MemoryEntry, MemoryEntryArray
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_system.py"


def bench() -> ModuleType:
    spec = importlib.util.spec_from_file_location("bench_system", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("bench_system", module)  # its dataclasses look themselves up
    spec.loader.exec_module(module)
    return module


def test_cdr_stamp_and_sequence_length() -> None:
    b = bench()
    for frame_id in ("", "m", "map", "camera_color_optical_frame"):
        msg = MemoryEntryArray(entries=[MemoryEntry() for _ in range(7)])
        msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 250_000_000
        msg.header.frame_id = frame_id
        data = serialize_message(msg)
        assert b.cdr_stamp(data) == 12_250_000_000
        assert b.cdr_sequence_after_header(data, 16) == 7
        msg.session, msg.revision, msg.full = 2**63 - 1, 5, True
        assert b.cdr_sequence_after_header(serialize_message(msg), 16) == 7
        detections = Detections(detections=[Detection() for _ in range(3)])
        detections.header.frame_id = frame_id
        assert b.cdr_sequence_after_header(serialize_message(detections)) == 3
    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = 3, 5
    assert b.cdr_stamp(serialize_message(clock)) == 3_000_000_005


def test_tiny_run_same_steps(tmp_path: Path) -> None:
    out = tmp_path / "figures.json"
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "--goals", "sofa", "--max-steps", "6", "--width", "160",
         "--height", "120", "--domain-id", os.environ["ROS_DOMAIN_ID"], "--json", str(out)],
        capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    figures = json.loads(out.read_text())
    assert figures["same_steps"]
    steps = figures["inprocess"]["goals"][0]["steps"]
    # The timing run (a light probe) and the hop profile's run (every topic) alike.
    assert figures["ros"]["goals"][0]["steps"] == figures["ros_probed"]["goals"][0]["steps"]
    assert figures["ros"]["goals"][0]["steps"] == steps
    assert figures["ratio"]["median"] > 0 and figures["ratio_probed"]["median"] > 0
    assert figures["hops"]["frame published -> next /clock (whole step)"]["source"]["n"] > 0
    assert figures["memory_entries"], "memory/entries was probed"
