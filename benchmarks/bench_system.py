"""In-process vs ROS per-step time of the same goals in one run, and where a ROS step goes.

The mission's goals (world, seed, start, step budget, one lifelong group) run twice: through
the in-process harness (:class:`~oval_ros.benchmark.episode.BenchSystem`: the harness plus
the benchmark's per-module stopwatches) and through the graph of installed executables as
``oval_mission`` starts and drives it (:class:`~oval_ros.mission.graph.NodeGraph`,
:class:`~oval_ros.mission.client.MissionClient`). Step time is the time from one frame to
the next (the first step of a goal left out, in both). The graph runs twice. A probe node
(own context, executor and thread) takes topics raw, reads stamps and sequence lengths from
the CDR bytes without decoding, and keeps per frame stamp and topic the publisher's DDS
source timestamp and the arrival time here. In the first run it takes /clock, camera/pose and
navigation/status only: the step times and the ratio come from that run. In the second it
takes every topic of the graph, three images a frame included, which costs the 2-core
machine CPU the graph needs: the hop profile and the nodes' CPU come from that run.

Run: source scripts/env.sh && python benchmarks/bench_system.py [--quick] [--json PATH]
(without PYTHONPATH=., so the in-process harness runs the installed package, as the nodes do).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import platform
import shutil
import struct
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np

import oval_ros
from oval_ros.benchmark.episode import BenchSystem, RunSettings
from oval_ros.benchmark.methods import method_config
from oval_ros.benchmark.records import TIMED_MODULES
from oval_ros.mission.cli import DEFAULT_GOALS, mission_graph
from oval_ros.mission.graph import NodeGraph, ros_environment
from sim_bridge.labeller import evaluation_category_of
from sim_bridge.session import default_start
from sim_bridge.simulator import Observation
from sim_bridge.world_generator import generate_world

QUICK_GOALS = 2
QUICK_STEPS = 40

# Topics the probe takes: (name, message type as "package/msg/Type", first field after the
# header is a sequence whose length is kept, delivery). Reliable, volatile: best effort
# loses about half of the 320x240 images; /clock is published best effort.
PROBED: tuple[tuple[str, str, bool, str], ...] = (
    ("/clock", "rosgraph_msgs/msg/Clock", False, "clock"),
    ("camera/pose", "geometry_msgs/msg/PoseStamped", False, "reliable"),
    ("camera/camera_info", "sensor_msgs/msg/CameraInfo", False, "reliable"),
    ("camera/segmentation/image_raw", "sensor_msgs/msg/Image", False, "reliable"),
    ("camera/depth/image_raw", "sensor_msgs/msg/Image", False, "reliable"),
    ("camera/color/image_raw", "sensor_msgs/msg/Image", False, "reliable"),
    ("detections", "oval_interfaces/msg/Detections", True, "reliable"),
    ("map", "nav_msgs/msg/OccupancyGrid", False, "reliable"),
    ("frontiers", "oval_interfaces/msg/FrontierArray", True, "reliable"),
    ("memory/changes", "oval_interfaces/msg/MemoryEntryArray", True, "reliable"),
    ("memory/entries", "oval_interfaces/msg/MemoryEntryArray", True, "reliable"),
    ("navigation/status", "oval_interfaces/msg/NavigationStatus", False, "reliable"),
)
STATUS = "navigation/status"
FRAME_TOPICS = tuple(t for t, *_ in PROBED if t != STATUS)
CLOCK, POSE, INFO = "/clock", "camera/pose", "camera/camera_info"
# What the timing run probes: a frame's start and the navigation's answer, small messages.
LIGHT = (CLOCK, POSE, STATUS)
EVERY_TOPIC = tuple(t for t, *_ in PROBED)
SEG, DEPTH, RGB = ("camera/segmentation/image_raw", "camera/depth/image_raw",
                   "camera/color/image_raw")
DETECTIONS, MAP, FRONTIERS = "detections", "map", "frontiers"
# The memory's per-frame output (its changes) and its snapshots.
CHANGES, ENTRIES = "memory/changes", "memory/entries"

# Per-stage hops: (what, the topic it ends with, the inputs it starts from).
STAGES: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("sim_bridge: /clock -> camera/color (convert + publish)", RGB, (CLOCK,)),
    ("auto_labeller: seg + depth -> detections", DETECTIONS, (SEG, DEPTH)),
    ("mapping: depth + info + pose -> map", MAP, (DEPTH, INFO, POSE)),
    ("mapping: map -> frontiers", FRONTIERS, (MAP,)),
    ("memory: detections + rgb + depth + info + pose -> changes", CHANGES,
     (DETECTIONS, RGB, DEPTH, INFO, POSE)),
    ("navigation: all parts -> status (action sent)", STATUS,
     (DETECTIONS, MAP, FRONTIERS, CHANGES, POSE, INFO)),
    ("sim_bridge: status -> next /clock (request, step, render)", "next", (STATUS,)),
)


# -- the machine ---------------------------------------------------------------------------
def machine() -> str:
    """The machine the figures come from."""
    return (f"{platform.machine()} | {' '.join(platform.uname()[:3])} | {os.cpu_count()} "
            f"CPUs | Python {sys.version.split()[0]}")


def load_average() -> str:
    """The 1, 5 and 15 min load averages."""
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of a running process (Linux /proc); NaN when unreadable."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()
    except OSError:
        return math.nan
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def own_cpu_seconds() -> float:
    """User + system CPU seconds of this process, all threads."""
    t = os.times()
    return t.user + t.system


# -- statistics ----------------------------------------------------------------------------
def stats(values: Sequence[float]) -> dict[str, float]:
    """n, median, p90 and mean of ``values`` (NaN when empty)."""
    if not values:
        return {"n": 0, "median": math.nan, "p90": math.nan, "mean": math.nan}
    a = np.asarray(values, float)
    return {"n": int(a.size), "median": float(np.median(a)),
            "p90": float(np.percentile(a, 90)), "mean": float(a.mean())}


# -- CDR (the probe never decodes a message) -----------------------------------------------
def _byte_order(data: bytes) -> str:
    if len(data) < 12 or data[0] != 0 or data[1] not in (0, 1):
        raise ValueError(f"not plain CDR (encapsulation {data[:2]!r})")
    return "<" if data[1] == 1 else ">"


def cdr_stamp(data: bytes) -> int:
    """Stamp (ns) of a CDR message whose first field is a Header or a Time."""
    sec, nanosec = struct.unpack_from(_byte_order(data) + "iI", data, 4)
    return int(sec) * 1_000_000_000 + int(nanosec)


def cdr_sequence_after_header(data: bytes, skip: int = 0) -> int:
    """Length of the sequence that follows the Header of a CDR message, after ``skip``
    bytes of 8-byte fields (plain CDR aligns them to 8) and, for the memory's messages, one
    bool (``skip`` > 0)."""
    order = _byte_order(data)
    (frame_id_length,) = struct.unpack_from(order + "I", data, 12)
    offset = 16 + frame_id_length
    if skip:  # MemoryEntryArray: session and revision (uint64), then full (bool)
        offset += -(offset - 4) % 8 + skip + 1
    offset += -(offset - 4) % 4  # aligned from the start of the body, after 4 bytes
    (count,) = struct.unpack_from(order + "I", data, offset)
    return int(count)


# -- the probe -----------------------------------------------------------------------------
@dataclass(frozen=True)
class Arrival:
    """One message as the probe got it: its stamp, the publisher's DDS source timestamp
    and the arrival here (ns, system clock), its size and the kept sequence length (-1)."""

    stamp_ns: int
    source_ns: int
    arrival_ns: int
    size: int
    count: int


class TopicLog:
    """A raw subscription's callback: every message's :class:`Arrival`."""

    def __init__(self, counted: bool, skip: int = 0) -> None:
        self.counted = counted
        self.skip = skip  # bytes of 8-byte fields between the Header and the sequence
        self.arrivals: list[Arrival] = []
        self.unreadable = 0

    def __call__(self, data: bytes, info: dict[str, Any]) -> None:
        """Keep one message (rclpy passes the message info as the second argument)."""
        now = time.time_ns()
        try:
            stamp = cdr_stamp(data)
            count = cdr_sequence_after_header(data, self.skip) if self.counted else -1
        except (ValueError, struct.error):
            self.unreadable += 1
            return
        source = int(info.get("source_timestamp") or now)
        self.arrivals.append(Arrival(stamp, source, now, len(data), count))


class Probe:
    """An rclpy node on a private context subscribed raw to ``topics`` (of :data:`PROBED`),
    spun by a thread of its own once :meth:`start` is called."""

    def __init__(self, topics: Sequence[str]) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rclpy.signals import SignalHandlerOptions

        from oval_ros import qos
        from oval_ros.mission.recorder import message_class

        profiles = {"clock": qos.CLOCK,
                    "reliable": QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)}
        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("bench_system_probe", context=self.context,
                                      enable_rosout=False, start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.logs: dict[str, TopicLog] = {}
        self.topics = tuple(topics)
        for topic, type_name, counted, delivery in (p for p in PROBED if p[0] in self.topics):
            # MemoryEntryArray: session and revision (2 x uint64) before its entries.
            self.logs[topic] = TopicLog(counted, 16 if topic in (CHANGES, ENTRIES) else 0)
            # rclpy passes the message info to a callback that takes two arguments.
            self.node.create_subscription(message_class(type_name), topic,
                                          cast(Any, self.logs[topic]), profiles[delivery],
                                          raw=True)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name="probe", daemon=True)

    def wait_matched(self, timeout: float) -> None:
        """Spin here until every probed topic has a publisher (TimeoutError after
        ``timeout`` s)."""
        deadline = time.monotonic() + timeout
        while missing := [t for t in self.topics if self.node.count_publishers(t) == 0]:
            if time.monotonic() > deadline:
                raise TimeoutError(f"probe: no publisher of {missing}")
            self.executor.spin_once(timeout_sec=0.05)

    def start(self) -> None:
        """Spin in a thread from now on."""
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set():
            self.executor.spin_once(timeout_sec=0.1)

    def close(self) -> None:
        """Stop the thread, destroy the node, shut the context down."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


# -- runs ----------------------------------------------------------------------------------
@dataclass
class GoalRun:
    """One goal on one harness; ``step_ms`` are its frame-to-frame times."""

    goal: str
    steps: int
    outcome: str
    success: bool
    memory_used: bool
    wall_s: float
    step_ms: list[float]
    modules_ms: dict[str, float] = field(default_factory=dict)  # in-process: per step

    def identity(self) -> tuple[int, str, bool, bool]:
        """What must be equal on both harnesses."""
        return (self.steps, self.outcome, self.success, self.memory_used)


def group_name(args: argparse.Namespace) -> str:
    """The episode group, as oval_mission names it."""
    return f"world{args.world_seed}-floor{args.floor}"


def run_inprocess(args: argparse.Namespace) -> list[GoalRun]:
    """The goals through :class:`BenchSystem` in this process."""
    world = generate_world(args.world_seed)
    start = default_start(world, args.floor, args.world_seed)
    settings = RunSettings(seed=args.seed, width=args.width, height=args.height,
                           max_steps=args.max_steps)
    runs: list[GoalRun] = []
    config = method_config("oval-default", settings.base_config())  # what the nodes run
    with BenchSystem(world, config, args.seed) as system:
        frames: list[float] = []
        observe = system.session.observe

        def timed_observe() -> Observation:
            frames.append(time.perf_counter())
            return observe()

        setattr(system.session, "observe", timed_observe)  # noqa: B010 (an instance's method)
        for i, goal in enumerate(args.goal_list):
            frames.clear()
            category = evaluation_category_of(goal) or goal
            t0 = time.perf_counter()
            r = system.run_episode(category, group_name(args), start if i == 0 else None,
                                   args.floor, typed=goal)
            wall = time.perf_counter() - t0
            steps_ms = [1e3 * d for d in np.diff(frames)[1:]]
            modules = {m: 1e3 * system.timing[m] / max(r.steps, 1) for m in TIMED_MODULES}
            runs.append(GoalRun(goal, r.steps, "stopped" if r.outcome.stopped
                                else "step_budget_exhausted", r.success,
                                r.outcome.memory_used, wall, steps_ms, modules))
    return runs


def cpu_ms_per_step(run: RosRun) -> dict[str, float]:
    """CPU ms per step of each process over a ROS run's goals."""
    steps = max(sum(r.steps for r in run.goals), 1)
    return {n: 1e3 * v / steps for n, v in run.cpu_s.items()}


@dataclass
class RosRun:
    """The ROS run: per goal, the probe's logs, goal windows (ns, system clock), CPU."""

    goals: list[GoalRun]
    logs: dict[str, TopicLog]
    windows: list[tuple[int, int]]
    startup_s: float
    cpu_s: dict[str, float]
    error: str = ""


def run_ros(args: argparse.Namespace, work: Path, say: Callable[[str], None],
            topics: Sequence[str]) -> RosRun:
    """The goals through the graph of installed executables, ``topics`` probed."""
    work.mkdir(parents=True, exist_ok=True)
    env = ros_environment(args.domain_id, work / "ros_log")
    env["ROS_HOME"] = str(work / "ros_home")
    os.environ.update(env)  # this process's contexts use the same settings
    # Imported after the environment is set: rclpy reads it at initialisation.
    from oval_ros.mission.client import GoalRecord, MissionClient, MissionError

    graph = NodeGraph(env, work / "logs", mission_graph(args, work))
    client: MissionClient | None = None
    probe: Probe | None = None
    run = RosRun([], {}, [], 0.0, {})
    t0 = time.monotonic()
    try:
        graph.start()
        client = MissionClient()
        client.wait_ready(120.0)
        probe = Probe(topics)  # after wait_ready: it must not count as one of the streams' readers
        probe.wait_matched(60.0)
        probe.start()
        run.logs = probe.logs
        client.start_group(args.world_seed, args.floor, 120.0)
        run.startup_s = time.monotonic() - t0
        cpu0 = {n: cpu_seconds(p.pid) for n, p in graph.procs.items()}
        own0 = own_cpu_seconds()
        for i, goal in enumerate(args.goal_list):
            if graph.dead():
                raise MissionError(f"nodes exited: {graph.dead()} (see {work / 'logs'})")
            if i:
                client.continue_group(120.0)
            begin, w0 = time.time_ns(), time.perf_counter()
            record = client.run_goal(GoalRecord(i, goal, evaluation_category_of(goal)),
                                     group_name(args), args.goal_timeout)
            run.windows.append((begin, time.time_ns()))
            run.goals.append(GoalRun(goal, record.steps, record.outcome, record.success,
                                     record.memory_used, time.perf_counter() - w0, []))
            say(f"  ROS goal {i + 1} {goal!r}: {record.steps} steps in "
                f"{run.goals[-1].wall_s:.1f} s")
        run.cpu_s = {n: cpu_seconds(p.pid) - cpu0[n] for n, p in graph.procs.items()}
        run.cpu_s["this process (mission client + probe)"] = own_cpu_seconds() - own0
    except (MissionError, TimeoutError) as err:
        run.error = str(err)
    finally:
        if probe is not None:
            probe.close()
        if client is not None:
            client.close()
        graph.stop()
    return run


# -- the ROS run's frames and hops ----------------------------------------------------------
@dataclass
class Frame:
    """One frame of a goal: each topic's first message with its stamp, the status the
    navigation node published for it, and when the goal's next frame started."""

    stamp_ns: int
    goal: int
    parts: dict[str, Arrival]
    status: Arrival | None = None
    next_source_ns: int | None = None
    next_arrival_ns: int | None = None

    def start(self, by: str) -> int:
        """When the frame was published (``by`` = "source" or "arrival"): /clock, else
        its camera/pose."""
        first = self.parts.get(CLOCK) or self.parts[POSE]
        return first.source_ns if by == "source" else first.arrival_ns

    def time(self, topic: str, by: str) -> int | None:
        """When ``topic`` (or "next": the next frame) of this frame was published/arrived."""
        if topic == "next":
            return self.next_source_ns if by == "source" else self.next_arrival_ns
        a = self.status if topic == STATUS else self.parts.get(topic)
        if a is None:
            return None
        return a.source_ns if by == "source" else a.arrival_ns


def goal_frames(run: RosRun) -> list[Frame]:
    """The frames published while a goal ran (the start frame of each goal left out)."""
    first: dict[str, dict[int, Arrival]] = {}
    for topic in (t for t in FRAME_TOPICS if t in run.logs):
        by_stamp: dict[int, Arrival] = {}
        for a in run.logs[topic].arrivals:
            by_stamp.setdefault(a.stamp_ns, a)
        first[topic] = by_stamp
    stamps = sorted(set(first[CLOCK]) | set(first[POSE]))
    statuses = sorted(run.logs[STATUS].arrivals, key=lambda a: a.source_ns)
    frames: list[Frame] = []
    for stamp in stamps:
        parts = {t: by[stamp] for t, by in first.items() if stamp in by}
        probe = Frame(stamp, -1, parts)
        t = probe.start("arrival")
        goal = next((g for g, (b, e) in enumerate(run.windows) if b <= t <= e), -1)
        if goal >= 0:
            frames.append(Frame(stamp, goal, parts))
    for k, f in enumerate(frames):
        nxt = frames[k + 1] if k + 1 < len(frames) else None
        if nxt is not None and nxt.goal == f.goal:
            f.next_source_ns, f.next_arrival_ns = nxt.start("source"), nxt.start("arrival")
        end = f.next_source_ns or run.windows[f.goal][1]
        f.status = next((s for s in statuses if f.start("source") < s.source_ns < end), None)
    return frames


def ros_step_ms(frames: list[Frame], goal: int) -> list[float]:
    """Frame-to-frame times (ms, publish times) of one goal."""
    return [1e-6 * (f.next_source_ns - f.start("source")) for f in frames
            if f.goal == goal and f.next_source_ns is not None]


def hop_table(frames: list[Frame]) -> dict[str, dict[str, dict[str, float]]]:
    """Per hop, stats (ms) by publish time and by arrival at the probe."""
    table: dict[str, dict[str, dict[str, float]]] = {}
    cumulative = [(f"frame published (/clock) -> {t}", t, None) for t in FRAME_TOPICS[1:]]
    cumulative += [("frame published -> navigation/status (action sent)", STATUS, None),
                   ("frame published -> next /clock (whole step)", "next", None)]
    staged = [(name, end, starts) for name, end, starts in STAGES]
    for name, end, starts in [*cumulative, *staged]:
        row: dict[str, dict[str, float]] = {}
        for by in ("source", "arrival"):
            values = []
            for f in frames:
                t_end = f.time(end, by)
                begin = ([f.start(by)] if starts is None
                         else [f.time(s, by) for s in starts])
                if t_end is None or any(b is None for b in begin):
                    continue
                values.append(1e-6 * (t_end - max(b for b in begin if b is not None)))
            row[by] = stats(values)
        table[name] = row
    return table


def frame_offsets(frames: list[Frame]) -> list[dict[str, Any]]:
    """Per frame (for --json): each topic's, the status' and the next frame's publish time
    (ms after the frame's start)."""
    out = []
    for f in frames:
        start = f.start("source")
        offsets = {t: 1e-6 * (t_ns - start) for t in (*FRAME_TOPICS, STATUS, "next")
                   if (t_ns := f.time(t, "source")) is not None}
        out.append({"stamp_ns": f.stamp_ns, "goal": f.goal, "offsets_ms": offsets})
    return out


def memory_growth(frames: list[Frame]) -> list[dict[str, float]]:
    """Per frame: the memory's size (entries of the newest snapshot so far), the bytes of
    the frame's memory/changes message, the memory stage and the step (ms)."""
    out = []
    memory_stage = STAGES[4]
    size = 0
    for k, f in enumerate(frames):
        snapshot = f.parts.get(ENTRIES)
        if snapshot is not None:
            size = snapshot.count
        e = f.parts.get(CHANGES)
        if e is None:
            continue
        inputs = [f.time(s, "source") for s in memory_stage[2]]
        stage = (1e-6 * (e.source_ns - max(t for t in inputs if t is not None))
                 if all(t is not None for t in inputs) else math.nan)
        step = (1e-6 * (f.next_source_ns - f.start("source"))
                if f.next_source_ns is not None else math.nan)
        out.append({"frame": k, "goal": f.goal, "entries": size, "bytes": e.size,
                    "memory_stage_ms": stage, "step_ms": step})
    return out


# -- printing ------------------------------------------------------------------------------
def goal_table(title: str, runs: list[GoalRun], say: Callable[[str], None]) -> dict[str, Any]:
    """Print one harness's goals and totals; return the totals."""
    say(title)
    say(f"  {'goal':<18} {'steps':>5} {'wall s':>7} {'ms/step median':>14} {'mean':>7}  outcome")
    for r in runs:
        s = stats(r.step_ms)
        say(f"  {r.goal!r:<18} {r.steps:>5} {r.wall_s:>7.1f} {s['median']:>14.1f} "
            f"{s['mean']:>7.1f}  {r.outcome}{' (success)' if r.success else ''}")
    every = [v for r in runs for v in r.step_ms]
    total = stats(every)
    say(f"  {'all':<18} {sum(r.steps for r in runs):>5} {sum(r.wall_s for r in runs):>7.1f} "
        f"{total['median']:>14.1f} {total['mean']:>7.1f}")
    return total


def print_hops(table: dict[str, dict[str, dict[str, float]]],
               say: Callable[[str], None]) -> None:
    """The hop profile."""
    say(f"  {'hop (ms)':<60} {'median':>7} {'p90':>7}  {'arrival med':>11} {'p90':>7} "
        f"{'n':>5}")
    for name, row in table.items():
        src, arr = row["source"], row["arrival"]
        say(f"  {name:<60} {src['median']:>7.1f} {src['p90']:>7.1f}  "
            f"{arr['median']:>11.1f} {arr['p90']:>7.1f} {src['n']:>5}")


def print_growth(growth: list[dict[str, float]], say: Callable[[str], None]) -> dict[str, Any]:
    """The memory's size over the run and whether the step grows with it."""
    if not growth:
        say("  no memory/changes message during the goals")
        return {}
    picks = sorted({round(i * (len(growth) - 1) / 7) for i in range(8)})
    say(f"  {'frame':>5} {'goal':>4} {'entries':>7} {'chg KiB':>8} {'memory stage ms':>15} "
        f"{'step ms':>8}")
    for i in picks:
        g = growth[i]
        say(f"  {g['frame']:>5} {g['goal'] + 1:>4} {g['entries']:>7} {g['bytes'] / 1024:>8.1f} "
            f"{g['memory_stage_ms']:>15.1f} {g['step_ms']:>8.1f}")
    counts = np.array([g["entries"] for g in growth], float)
    quartiles: list[dict[str, float]] = []
    edges = np.percentile(counts, [0, 25, 50, 75, 100])
    for lo, hi in itertools.pairwise(edges):
        sel = [g for g in growth if lo <= g["entries"] <= hi]
        quartiles.append({"entries_from": float(lo), "entries_to": float(hi),
                          "step_ms": stats([g["step_ms"] for g in sel
                                            if math.isfinite(g["step_ms"])])["median"],
                          "memory_stage_ms": stats([g["memory_stage_ms"] for g in sel if
                                                    math.isfinite(g["memory_stage_ms"])])[
                              "median"]})
    say("  by entry-count quartile: " + "; ".join(
        f"{q['entries_from']:.0f}-{q['entries_to']:.0f} entries: step {q['step_ms']:.0f} ms, "
        f"memory {q['memory_stage_ms']:.0f} ms" for q in quartiles))
    fit: dict[str, float] = {}
    for key in ("step_ms", "memory_stage_ms"):
        pts = [(g["entries"], g[key]) for g in growth if math.isfinite(g[key])]
        if len(pts) > 2 and len({p[0] for p in pts}) > 1:
            x, y = np.array(pts, float).T
            fit[key] = float(np.polyfit(x, y, 1)[0])
    say(f"  linear fit: step +{fit.get('step_ms', math.nan):.2f} ms, memory stage "
        f"+{fit.get('memory_stage_ms', math.nan):.2f} ms per entry; "
        f"{growth[-1]['bytes'] / max(growth[-1]['entries'], 1):.0f} bytes per entry at the end")
    return {"quartiles": quartiles, "ms_per_entry": fit}


# -- main ----------------------------------------------------------------------------------
def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """Command-line options."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--world-seed", type=int, default=4, help="generated world (default 4)")
    p.add_argument("--floor", type=int, default=0, help="floor of the world (default 0)")
    p.add_argument("--goals", default=None,
                   help=f"comma-separated goals (default {DEFAULT_GOALS!r}; --quick: the "
                   f"first {QUICK_GOALS})")
    p.add_argument("--seed", type=int, default=0, help="labeller and agent seed")
    p.add_argument("--width", type=int, default=320, help="camera width (default 320)")
    p.add_argument("--height", type=int, default=240, help="camera height (default 240)")
    p.add_argument("--max-steps", type=int, default=None,
                   help=f"step budget per goal (default 500; --quick: {QUICK_STEPS})")
    p.add_argument("--quick", action="store_true",
                   help=f"{QUICK_GOALS} goals of {QUICK_STEPS} steps at most")
    p.add_argument("--domain-id", type=int, default=47,
                   help="private ROS_DOMAIN_ID of the graph (0-101; default 47)")
    p.add_argument("--goal-timeout", type=float, default=900.0,
                   help="wall-clock seconds allowed per goal over ROS")
    p.add_argument("--json", type=Path, default=None, help="write the figures here")
    p.add_argument("--keep", action="store_true",
                   help="keep the nodes' logs and database (else removed after a good run)")
    args = p.parse_args(argv)
    args.rehearsal = False  # the stepped graph: the one the in-process harness mirrors
    args.continuous = False
    goals = args.goals or (",".join(DEFAULT_GOALS.split(",")[:QUICK_GOALS]) if args.quick
                           else DEFAULT_GOALS)
    args.goal_list = [g.strip() for g in goals.split(",") if g.strip()]
    if args.max_steps is None:
        args.max_steps = QUICK_STEPS if args.quick else 500
    if not args.goal_list:
        p.error("--goals: give at least one goal")
    if not 0 <= args.domain_id <= 101:
        p.error("--domain-id must be in 0..101")
    return args


def main(argv: list[str] | None = None) -> int:
    """Run both harnesses, print the figures and the machine; 0 when both took the same
    steps, 1 when they differ, 2 when the ROS run failed."""
    args = parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="bench_system_"))

    def say(line: str) -> None:
        print(line, flush=True)

    say(f"machine: {machine()}")
    say(f"load average at start: {load_average()}")
    say(f"world {args.world_seed} floor {args.floor}, goals {args.goal_list}, seed {args.seed}, "
        f"{args.width}x{args.height}, at most {args.max_steps} steps per goal, "
        f"ROS_DOMAIN_ID {args.domain_id}; oval_ros from {Path(oval_ros.__file__).parent}")
    if not Path(oval_ros.__file__).resolve().is_relative_to(Path(sys.prefix).resolve()):
        say("  note: the in-process harness runs this checkout, the nodes the installed package")
    out: dict[str, Any] = {"machine": machine(), "load_start": os.getloadavg(),
                           "options": {k: (str(v) if isinstance(v, Path) else v)
                                       for k, v in vars(args).items()}}
    inproc = run_inprocess(args)
    in_total = goal_table("in-process (BenchSystem):", inproc, say)
    steps = max(sum(r.steps for r in inproc), 1)
    modules = {m: sum(r.modules_ms[m] * r.steps for r in inproc) / steps for m in TIMED_MODULES}
    say("  modules, ms/step: " + ", ".join(f"{m} {v:.1f}" for m, v in modules.items()))
    say(f"load average after the in-process run: {load_average()}")
    say("ROS, probing /clock, camera/pose and navigation/status (the timing run):")
    ros = run_ros(args, work / "timing", say, LIGHT)
    say("ROS, probing every topic (the hop profile's run):")
    probed = run_ros(args, work / "probed", say, EVERY_TOPIC)
    out.update(inprocess={"goals": [asdict(r) for r in inproc], "total": in_total,
                          "modules_ms_per_step": modules})
    code, totals, ratios, frames = 0, {}, {}, []
    for name, run in (("timing run", ros), ("every topic probed", probed)):
        frames = goal_frames(run) if run.logs else []
        for g, r in enumerate(run.goals):
            r.step_ms = ros_step_ms(frames, g)
        if run.error:
            say(f"ROS run ({name}) failed: {run.error} (logs in {work})")
            code = 2
        totals[name] = goal_table(f"ROS graph, {name} (start-up {run.startup_s:.1f} s):",
                                  run.goals, say)
        same = [a.identity() == b.identity() for a, b in zip(inproc, run.goals, strict=False)]
        if len(run.goals) == len(inproc) and all(same):
            say("same steps, outcome, success and memory use as in-process: yes")
        else:
            code = code or 1
            for a, b in zip(inproc, run.goals, strict=False):
                if a.identity() != b.identity():
                    say(f"  DIFFER {a.goal!r}: in-process {a.identity()} vs ROS "
                        f"{b.identity()} (steps, outcome, success, memory used)")
        ratios[name] = {k: totals[name][k] / in_total[k] if in_total[k] else math.nan
                        for k in ("median", "mean")}
        say(f"ratio ROS ({name}) / in-process per step: median "
            f"{ratios[name]['median']:.2f}x, mean {ratios[name]['mean']:.2f}x "
            "(target <= 1.15x for the timing run)")
    # From here on, the run with every topic probed: its frames are the last ones read.
    table = hop_table(frames)
    say(f"ROS hop profile over {len(frames)} frames (publish = DDS source timestamps; "
        "arrival = at the probe):")
    print_hops(table, say)
    cpu_timing, cpu_probed = cpu_ms_per_step(ros), cpu_ms_per_step(probed)
    say("CPU per step (ms), timing run / every topic probed: " + ", ".join(
        f"{n} {v:.0f} / {cpu_probed.get(n, math.nan):.0f}" for n, v in cpu_timing.items()))
    unreadable = {t: log.unreadable for t, log in probed.logs.items() if log.unreadable}
    if unreadable:
        say(f"  probe: unreadable messages {unreadable}")
    say("memory over the ROS run (size from memory/entries, bytes of memory/changes):")
    growth = memory_growth(frames)
    growth_summary = print_growth(growth, say)
    say(f"load average at end: {load_average()}")
    for key, run, name, cpu in (("ros", ros, "timing run", cpu_timing),
                                ("ros_probed", probed, "every topic probed", cpu_probed)):
        out[key] = {"goals": [asdict(r) for r in run.goals], "total": totals[name],
                    "startup_s": run.startup_s, "error": run.error,
                    "cpu_ms_per_step": cpu}
    out.update(same_steps=code == 0, ratio=ratios["timing run"],
               ratio_probed=ratios["every topic probed"], hops=table,
               frames=frame_offsets(frames), memory_entries=growth,
               memory_growth=growth_summary, load_end=os.getloadavg())
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=1, allow_nan=True))
        say(f"figures: {args.json}")
    if args.keep or code == 2:
        say(f"logs: {work}")
    else:
        shutil.rmtree(work, ignore_errors=True)
    return code


if __name__ == "__main__":
    sys.exit(main())
