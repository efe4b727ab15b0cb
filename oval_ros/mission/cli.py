"""``oval_mission``: start the whole graph, send a sequence of goals, write a report.

Every node runs as its own process with localhost-only discovery on a private ROS domain;
all of them are stopped cleanly at the end, on an error, and on Ctrl-C.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import signal
import sys
import time
from dataclasses import asdict
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from oval_ros.benchmark.memory_quality import EntryView, memory_quality
from oval_ros.mission.graph import NodeGraph, ros_environment
from oval_ros.mission.graphs import (
    NodeSpec,
    ParameterValue,
    rehearsal_graph,
    simulated_graph,
    with_parameters,
)
from sim_bridge.labeller import evaluation_category_of
from sim_bridge.world import World
from sim_bridge.world_generator import generate_world

if TYPE_CHECKING:
    from oval_ros.mission.client import MissionClient
    from oval_ros.mission.recorder import RecorderProcess

DEFAULT_GOALS = "cup,remote control,sofa,bed,fridge"


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """Command-line options."""
    p = argparse.ArgumentParser(
        prog="oval_mission",
        description="Run the node graph as processes (sim_bridge, auto_labeller, mapping, "
        "memory and navigation; with --rehearsal the real robot's graph on the simulated "
        "base), ask for open-vocabulary goals one after another (one lifelong episode "
        "group), and report outcome, steps, path length and SPL per goal.")
    p.add_argument("--world-seed", type=int, default=4, help="generated world (default 4)")
    p.add_argument("--floor", type=int, default=0, help="floor of the world (default 0)")
    p.add_argument("--goals", default=DEFAULT_GOALS,
                   help=f"comma-separated open-vocabulary goals (default {DEFAULT_GOALS!r})")
    p.add_argument("--seed", type=int, default=0, help="labeller and agent seed")
    p.add_argument("--resolution", default="320x240", help="camera WxH (default 320x240)")
    p.add_argument("--max-steps", type=int, default=500, help="step budget per goal")
    p.add_argument("--domain-id", type=int,
                   default=int(os.environ.get("OVAL_MISSION_DOMAIN_ID", "57")),
                   help="private ROS_DOMAIN_ID of the mission's graph (0-101; default 57)")
    p.add_argument("--out", type=Path, default=None,
                   help="report folder (default reports/mission-<time>)")
    p.add_argument("--goal-timeout", type=float, default=900.0,
                   help="wall-clock seconds allowed per goal")
    p.add_argument("--record", nargs="?", const="", default=None, metavar="PATH",
                   help="record every topic of the graph (camera streams, detections, map, "
                   "frontiers, memory, navigation status and markers, poses, /clock and any "
                   "topic that appears later) into a rosbag2 bag with MCAP storage at PATH "
                   "(default <out>/bag; must not exist), by a recorder process of its own; "
                   "read it with `ros2 bag info/play`, Foxglove or the rosbags library")
    p.add_argument("--rehearsal", action="store_true",
                   help="the real robot's graph in simulation: the simulator as a "
                   "velocity-driven base publishing only what drivers publish, detections "
                   "from the detector node through a stand-in model server, the camera pose "
                   "from odometry, actions driven by base_controller")
    p.add_argument("--detector-latency", type=float, default=0.2,
                   help="--rehearsal: seconds the stand-in model server takes per image "
                   "(default 0.2)")
    p.add_argument("--continuous", action="store_true",
                   help="--rehearsal: the navigation's continuous mode (planned paths followed "
                   "by base_controller while perceiving) instead of discrete actions")
    args = p.parse_args(argv)
    if args.continuous and not args.rehearsal:
        p.error("--continuous needs --rehearsal (a velocity-driven base)")
    if not 0.0 <= args.detector_latency <= 30.0:
        p.error("--detector-latency must be within 0..30 s")
    args.goal_list = [g.strip() for g in args.goals.split(",") if g.strip()]
    if not args.goal_list:
        p.error("--goals: give at least one goal")
    try:
        args.width, args.height = (int(v) for v in args.resolution.lower().split("x"))
    except ValueError:
        p.error(f"--resolution must look like 320x240, got {args.resolution!r}")
    if not 0 <= args.domain_id <= 101:
        p.error("--domain-id must be in 0..101")
    return args


def mission_graph(args: argparse.Namespace, out: Path) -> list[NodeSpec]:
    """The graph the mission starts: the stepped simulator's (default) or, with
    ``--rehearsal``, the real robot's graph on the simulated base. Per run: one world, one
    seed, the memory database in the report folder, and no frame before the mission's own
    reset (frame stamps, and with them the labeller's per-frame noise, then match an
    in-process run of the same seed)."""
    world = {"world_seed": args.world_seed, "floor": args.floor, "width": args.width,
             "height": args.height, "load_on_start": False}
    graph = (rehearsal_graph(args.seed, args.max_steps, args.detector_latency)
             if args.rehearsal else simulated_graph(args.seed, args.max_steps))
    per_node: dict[str, dict[str, ParameterValue]] = {
        "sim_bridge": world,
        "memory": {"db_path": str(out / "memory.sqlite"),
                   "scene_key": f"world{args.world_seed}-floor{args.floor}"},
    }
    if args.continuous:
        per_node["navigation"] = {"motion_mode": "continuous"}
    return [with_parameters(spec, **per_node.get(spec.name, {})) for spec in graph]


def _terminate(signum: int, frame: FrameType | None) -> None:
    """SIGTERM (a supervisor, `timeout`) stops the mission as Ctrl-C does: the graph is
    stopped, not orphaned. Once: the stop itself must not be interrupted."""
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``oval_mission``; returns the process exit code."""
    args = parse_args(argv)
    signal.signal(signal.SIGTERM, _terminate)
    out = args.out or Path("reports") / time.strftime("mission-%Y%m%d-%H%M%S")
    bag = None if args.record is None else Path(args.record) if args.record else out / "bag"
    if bag is not None and bag.exists():
        print(f"oval_mission: --record: {bag} exists already (bags are never overwritten)",
              file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    env = ros_environment(args.domain_id, out / "ros_log")
    os.environ.update(env)  # this process's own rclpy context uses the same settings
    # Imported after the environment is set: rclpy reads it at initialisation.
    from oval_ros.mission.client import GoalRecord, MissionClient, MissionError
    from oval_ros.mission.recorder import RecorderProcess
    from oval_ros.mission.report import write_report

    world = generate_world(args.world_seed)
    graph = NodeGraph(env, out / "logs", mission_graph(args, out))
    log_lines: list[str] = []

    def say(line: str) -> None:
        print(line, flush=True)
        log_lines.append(line)

    say(f"oval_mission: world {world.name} floor {args.floor}, goals {args.goal_list}, "
        f"seed {args.seed}, {args.width}x{args.height}, ROS_DOMAIN_ID {args.domain_id}")
    say(f"machine: {platform.machine()} {platform.system()} {os.cpu_count()} CPUs, "
        f"Python {platform.python_version()}")
    records: list[GoalRecord] = []
    code = 0
    client = None
    recorder = None if bag is None else RecorderProcess(bag, env, out / "logs" / "recorder.log")
    try:
        if recorder is not None:
            recorder.start()  # before the nodes: it sees every topic from its first message
            say(f"recording every topic to {bag}")
        graph.start()
        client = MissionClient(rehearsal=args.rehearsal)
        client.wait_ready(120.0)
        if recorder is not None:
            wait_recorder(client, recorder, out)
        group = f"world{args.world_seed}-floor{args.floor}"
        for i, goal in enumerate(args.goal_list):
            if graph.dead():
                raise MissionError(f"nodes exited: {graph.dead()} (see {out / 'logs'})")
            if i == 0:
                client.start_group(args.world_seed, args.floor, 120.0)
            else:
                client.continue_group(120.0)
            record = GoalRecord(i, goal, evaluation_category_of(goal))
            client.run_goal(record, group, args.goal_timeout)
            record.memory_quality = evaluate_memory(world, args.floor, record.entries,
                                                    client.max_pixels, client.frame_pixels)
            records.append(record)
            say(format_row(record))
            say(format_memory(record.memory_quality))
    except KeyboardInterrupt:
        say("interrupted: stopping the graph")
        code = 130
    except MissionError as err:
        say(f"mission failed: {err}")
        code = 1
    finally:
        if client is not None:
            client.close()
        codes = graph.stop()
        say(f"nodes stopped: {codes}")
        if recorder is not None:  # after the nodes, so their last messages are in the bag
            say(f"recorder stopped: {recorder.stop()} (bag {bag})")
    say(format_totals(records))
    write_report(out, world, args.floor, records, log_lines, vars_of(args))
    print(f"report: {out}")
    return code


# Topics the recorder must read before the first frame, so that none of their messages is
# missing from the bag: the streams (their publishers keep only the last few frames) and
# the state the report is made of.
RECORDED_FROM_START = ("camera/color/image_raw", "camera/depth/image_raw",
                       "camera/segmentation/image_raw", "camera/camera_info", "camera/pose",
                       "pose", "detections", "map", "frontiers", "memory/entries",
                       "navigation/status")


def wait_recorder(client: MissionClient, recorder: RecorderProcess, out: Path) -> None:
    """Wait until the recorder reads RECORDED_FROM_START; MissionError if it exits."""
    # Imported here, like in main(): rclpy must see the mission's environment first.
    from oval_ros.mission.client import MissionError
    from oval_ros.mission.recorder import recorder_subscribed

    node = client.node
    client.wait(lambda: not recorder.running() or recorder_subscribed(node, RECORDED_FROM_START),
                60.0, "the recorder to subscribe to the graph's topics")
    if not recorder.running():
        raise MissionError(f"the recorder exited (see {out / 'logs' / 'recorder.log'})")


def vars_of(args: argparse.Namespace) -> dict[str, object]:
    """The options as JSON-ready values."""
    return {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()}


def format_row(r: object) -> str:
    """One line per goal."""
    d = asdict(r)  # type: ignore[call-overload]
    shortest = "n/a" if not math.isfinite(d["shortest"]) else f"{d['shortest']:.2f}"
    return (f"goal {d['index'] + 1} {d['goal']!r:>18}: {d['outcome']:<22} "
            f"success={'yes' if d['success'] else 'no ':<3} steps={d['steps']:<4} "
            f"path={d['travelled']:.2f} m  l={shortest} m  SPL={d['spl']:.3f}  "
            f"memory_used={'yes' if d['memory_used'] else 'no'}  ({d['seconds']:.0f} s)")


def evaluate_memory(world: World, floor: int, entries: list[dict[str, Any]],
                    max_pixels: NDArray[np.int64], frame_pixels: int) -> dict[str, float | int]:
    """Evaluator: the memory's quality against the world's instances on this floor."""
    views = [EntryView(int(e["id"]), str(e["label"]),
                       (float(e["position"][0]), float(e["position"][1]),
                        float(e["position"][2]))) for e in entries]
    objects = [o for o in world.objects if o.floor == floor]
    return memory_quality(views, objects, dict(enumerate(max_pixels.tolist())),
                          max(frame_pixels, 1)).to_dict()


def format_memory(q: dict[str, float | int]) -> str:
    """One line of memory quality."""
    return (f"  memory: {q['entries']} entries for {q['seen_objects']} seen objects "
            f"({q['entries_per_seen_object']:.2f} per seen object, "
            f"{q['entries_per_matched_object']:.2f} per matched object), label purity "
            f"{100 * q['label_purity']:.0f} %, recall {100 * q['recall']:.0f} %, "
            f"{q['phantoms']} phantoms")


def format_totals(records: list) -> str:
    """The mission's totals."""
    if not records:
        return "totals: no goal finished"
    n = len(records)
    sr = sum(r.success for r in records) / n
    mean_spl = sum(r.spl for r in records) / n
    return (f"totals: {n} goals, success rate {sr:.2f}, mean SPL {mean_spl:.3f}, "
            f"{sum(r.steps for r in records)} steps, "
            f"{sum(r.travelled for r in records):.2f} m")


if __name__ == "__main__":
    sys.exit(main())
