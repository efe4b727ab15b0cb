"""The mission's graph split across a lossy link (issue 27, "Lossy links").

Namespace A holds the robot's drivers: ``sim_bridge`` and ``auto_labeller``; namespace B
the robot's brain -- ``mapping``, ``memory``, ``navigation`` -- and the mission's client,
so every image, the detections and /clock cross the link, and the actions cross back.
The graph is the one ``oval_mission`` starts (:func:`oval_ros.mission.cli.mission_graph`),
each half on its own :class:`oval_ros.mission.graph.NodeGraph` run under ``ip netns exec``
with the link's DDS profile (:mod:`oval_testing.lossy_link`). The client runs in B as a
process of its own (``python -m oval_testing.split_mission drive``): rclpy opens its
sockets in the namespace of the process that creates them.

What a run reports: each goal's outcome, steps and wall time; the depth frames a reader in
B with the graph's sensor QoS received whole (a frame with a lost fragment and no resend
is never delivered: best-effort loses it whole, reliable resends the fragment); the drops
mapping and memory counted (their DropCounter warnings: a colour or depth image that never
came leaves its frame's other parts unmatched); the relay's packet counters.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from oval_ros.mission.cli import mission_graph, parse_args
from oval_ros.mission.graph import NodeGraph, ros_environment
from oval_ros.mission.graphs import NodeSpec, with_parameters
from oval_testing.lossy_link import LinkCounters, LossyLink

SIDE_A = ("sim_bridge", "auto_labeller")
SIDE_B = ("mapping", "memory", "navigation")
_REPO = Path(__file__).resolve().parents[1]
_DROP = re.compile(r"dropped input \((\w+)\): .*\[(\d+) so far\]")


@dataclass
class SplitResult:
    """One split run (``error`` '' = none)."""

    loss: float
    delay_s: float
    reliable: bool
    goals: list[dict[str, Any]] = field(default_factory=list)
    depth_frames_received: int = 0
    drops: dict[str, dict[str, int]] = field(default_factory=dict)  # node -> reason -> n
    counters: LinkCounters | None = None
    exit_codes: dict[str, int] = field(default_factory=dict)
    wall_s: float = 0.0
    error: str = ""

    @property
    def success_rate(self) -> float:
        """Successes over goals completed."""
        return sum(g["success"] for g in self.goals) / max(len(self.goals), 1)

    @property
    def steps(self) -> int:
        """Steps over all goals."""
        return sum(int(g["steps"]) for g in self.goals)

    @property
    def step_s(self) -> float:
        """Wall seconds per step over all goals."""
        return sum(float(g["seconds"]) for g in self.goals) / max(self.steps, 1)


def node_drops(log: Path) -> dict[str, int]:
    """A node's drop counts by reason, the last running count its log shows."""
    counts: dict[str, int] = {}
    if log.is_file():
        for match in _DROP.finditer(log.read_text(errors="replace")):
            counts[match[1]] = max(counts.get(match[1], 0), int(match[2]))
    return counts


def split_specs(specs: list[NodeSpec], reliable: bool) -> tuple[list[NodeSpec], list[NodeSpec]]:
    """The mission's nodes for A and B; ``reliable`` False turns the sensor subscriptions
    best-effort (the graph's default for a real robot's streams)."""
    if not reliable:
        specs = [with_parameters(s, reliable_sensors=False)
                 if "reliable_sensors" in s.parameters else s for s in specs]
    return ([s for s in specs if s.name in SIDE_A], [s for s in specs if s.name in SIDE_B])


def run_split(work: Path, goals: list[str], loss: float, delay_s: float, domain_id: int,
              seed: int = 0, reliable: bool = True, goal_timeout: float = 600.0,
              world_seed: int = 4) -> SplitResult:
    """One mission over the split graph; everything is stopped and the link torn down at
    the end, also on failure."""
    result = SplitResult(loss, delay_s, reliable)
    work.mkdir(parents=True, exist_ok=True)
    argv = ["--world-seed", str(world_seed), "--goals", ",".join(goals), "--seed", str(seed),
            "--domain-id", str(domain_id)]
    specs_a, specs_b = split_specs(mission_graph(parse_args(argv), work), reliable)
    base = ros_environment(domain_id, work / "ros_log")
    start = time.monotonic()
    with LossyLink(work / "link", loss, delay_s, seed) as link:
        graphs = [NodeGraph(link.environment(base, side, domain_id), work / "logs", nodes,
                            prefix=link.prefix(side))
                  for side, nodes in (("a", specs_a), ("b", specs_b))]
        out = work / "drive.json"
        try:
            for graph in graphs:
                graph.start()
            cmd = [*link.prefix("b"), sys.executable, "-m", "oval_testing.split_mission",
                   "drive", "--out", str(out), "--goal-timeout", str(goal_timeout),
                   "--reliable" if reliable else "--best-effort", *argv]
            with (work / "logs" / "drive.log").open("wb") as log:
                subprocess.run(cmd, env=link.environment(base, "b", domain_id), cwd=_REPO,
                               stdout=log, stderr=subprocess.STDOUT,
                               timeout=len(goals) * goal_timeout + 300)
            if out.is_file():
                driven = json.loads(out.read_text())
                result.goals, result.error = driven["goals"], driven["error"]
                result.depth_frames_received = driven["depth_frames"]
            else:
                result.error = f"the client wrote no result (see {work / 'logs/drive.log'})"
        except subprocess.TimeoutExpired:
            result.error = "the client ran past its time limit"
        finally:
            for graph in graphs:
                result.exit_codes.update(graph.stop())
            result.counters = link.counters()
    result.wall_s = time.monotonic() - start
    result.drops = {name: node_drops(work / "logs" / f"{name}.log") for name in SIDE_B}
    return result


def format_result(r: SplitResult) -> str:
    """One line per run."""
    c = r.counters
    link = (f"packets A->B {c.relayed_ab} relayed / {c.dropped_ab} dropped, B->A "
            f"{c.relayed_ba} / {c.dropped_ba}, TUN queue drops A {c.queue_dropped_a} B "
            f"{c.queue_dropped_b}" if c else "no counters")
    drops = {n: d for n, d in r.drops.items() if d}
    return (f"loss {100 * r.loss:.0f} % delay {1000 * r.delay_s:.0f} ms "
            f"{'reliable' if r.reliable else 'best-effort'}: SR {r.success_rate:.2f} "
            f"({sum(g['success'] for g in r.goals)}/{len(r.goals)}), {r.steps} steps, "
            f"{1000 * r.step_s:.0f} ms/step, depth frames received in B "
            f"{r.depth_frames_received}, drops {drops or 'none'}, {link}, wall "
            f"{r.wall_s:.0f} s" + (f", error: {r.error}" if r.error else ""))


def result_dict(r: SplitResult) -> dict[str, Any]:
    """JSON-ready."""
    d = asdict(r)
    d.update(success_rate=r.success_rate, steps=r.steps, step_s=r.step_s)
    return d


def drive(argv: list[str]) -> int:
    """The client in B: run the goals, count depth frames, write JSON to ``--out``."""
    p = argparse.ArgumentParser(prog="python -m oval_testing.split_mission drive")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--goal-timeout", type=float, required=True)
    p.add_argument("--reliable", dest="reliable", action="store_true")
    p.add_argument("--best-effort", dest="reliable", action="store_false")
    own, rest = p.parse_known_args(argv)
    args = parse_args(rest)
    # Imported here: rclpy reads the (namespace's) environment at initialisation.
    from sensor_msgs.msg import Image

    from oval_ros import qos
    from oval_ros.mission.client import GoalRecord, MissionClient, MissionError
    from sim_bridge.labeller import evaluation_category_of

    stamps: set[tuple[int, int]] = set()
    goals: list[dict[str, Any]] = []
    error = ""
    client = MissionClient()

    def on_depth(msg: Image) -> None:
        stamps.add((msg.header.stamp.sec, msg.header.stamp.nanosec))

    client.node.create_subscription(Image, "camera/depth/image_raw", on_depth,
                                    qos.sensor_subscription(own.reliable))
    group = f"world{args.world_seed}-floor{args.floor}"
    try:
        client.wait_ready(240.0)
        for i, goal in enumerate(args.goal_list):
            if i == 0:
                client.start_group(args.world_seed, args.floor, 240.0)
            else:
                client.continue_group(240.0)
            record = GoalRecord(i, goal, evaluation_category_of(goal))
            client.run_goal(record, group, own.goal_timeout)
            goals.append({"goal": goal, "outcome": record.outcome, "success": record.success,
                          "steps": record.steps, "spl": record.spl,
                          "seconds": record.seconds})
            print(f"goal {i + 1} {goal!r}: {record.outcome} steps={record.steps} "
                  f"({record.seconds:.0f} s)", flush=True)
    except MissionError as err:
        error = str(err)
    finally:
        client.close()
    own.out.write_text(json.dumps({"goals": goals, "error": error,
                                   "depth_frames": len(stamps)}))
    return 0


if __name__ == "__main__":
    if sys.argv[1:2] != ["drive"]:
        sys.exit("usage: python -m oval_testing.split_mission drive ...")
    sys.exit(drive(sys.argv[2:]))
