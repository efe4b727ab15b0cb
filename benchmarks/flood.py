"""The flood loop the flood benchmarks share: one installed node under a camera-rate stream.

Starts the node as a process, waits until it subscribes to every published topic, then
publishes a frame (the caller's messages, stamped with the system clock as a robot's drivers
stamp) at ``rate`` Hz for ``duration`` seconds. A frame is handled when the node's output
carries its stamp (the caller's ``watch`` records those); every ``every`` seconds one
:class:`Period` is printed: frames published and handled in it, the lag (frames published
after the newest handled one) and the node's resident set size.
"""

from __future__ import annotations

import math
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from oval_ros import qos
from oval_ros.mission.graph import ros_environment

# (stamp in ns, frame index, seconds since the flood began) -> {topic: message}
Frames = Callable[[int, int, float], dict[str, Any]]
# Subscribes the probe to the node's output, appending handled stamps to the list; returns
# the period's extra figure (e.g. memory entries), or None.
Watch = Callable[[Node, list[int]], Callable[[], int | None]]


@dataclass
class Period:
    """One reporting period."""

    t_end: float
    published: int
    handled: int
    lag_frames: int
    rss_mb: float
    extra: int | None = None


def machine() -> str:
    """The machine the figures come from."""
    load = " ".join(f"{v:.1f}" for v in os.getloadavg())
    return (f"{platform.machine()} | {' '.join(platform.uname()[:3])} | {os.cpu_count()} "
            f"CPUs | Python {sys.version.split()[0]} | load {load}")


def rss_mb(pid: int) -> float:
    """Resident set size of a process (MB), 0 when it is gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return 0.0


def flood(command: list[str], work: Path, domain_id: int, frames: Frames, watch: Watch,
          duration: float, every: float, rate: float) -> list[Period]:
    """Run ``command`` (the node) under the flood; the periods' figures."""
    env = ros_environment(domain_id, work / "log")
    log = (work / "node.log").open("wb")
    proc = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=env,
                            start_new_session=True)
    context = Context()
    rclpy.init(context=context, domain_id=domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("flood_probe", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    handled: list[int] = []
    extra = watch(node, handled)
    pubs = {topic: node.create_publisher(type(msg), topic, qos.SENSOR_PUB)
            for topic, msg in frames(0, 0, 0.0).items()}
    periods: list[Period] = []
    try:
        deadline = time.monotonic() + 60.0
        while not all(node.count_subscribers(t) for t in pubs):
            if time.monotonic() > deadline or proc.poll() is not None:
                raise RuntimeError(f"the node did not subscribe; log in {work}")
            executor.spin_once(timeout_sec=0.1)
        published: list[int] = []
        start = time.monotonic()
        next_frame, next_report = start, start + every
        counted = 0
        while len(periods) < math.ceil(duration / every):
            now = time.monotonic()
            if now >= next_frame:
                stamp = time.time_ns()
                for topic, msg in frames(stamp, len(published), now - start).items():
                    pubs[topic].publish(msg)
                published.append(stamp)
                # A late publisher does not catch up in a burst: a camera drops frames.
                next_frame = max(next_frame + 1.0 / rate, now)
            if now >= next_report:
                newest = max(handled, default=0)
                periods.append(Period(
                    round(now - start, 1), len(published) - sum(p.published for p in periods),
                    len(handled) - counted, sum(1 for s in published if s > newest),
                    round(rss_mb(proc.pid), 1), extra()))
                counted = len(handled)
                print(f"  {periods[-1]}", flush=True)
                next_report += every
            executor.spin_once(timeout_sec=max(0.0, min(next_frame, next_report)
                                               - time.monotonic()))
    finally:
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()
        proc.terminate()
        proc.wait(timeout=30)
        log.close()
    return periods
