"""Chaos during a lifelong run (issue 27): the mission's graph, nodes SIGKILLed and
restarted at chosen moments while the goals run.

The graph is the one ``oval_mission`` starts (:func:`oval_ros.mission.cli.mission_graph`
on :class:`oval_ros.mission.graph.NodeGraph`), driven by its client
(:class:`oval_ros.mission.client.MissionClient`). A :class:`Kill` names its moment by an
event, never by wall time: the ``status``-th ``navigation/status`` of goal ``goal`` (or
that goal's end, should it end first). At that moment, inside the status callback, the
victim gets SIGKILL and is started again at once; the goal goes on, and the graph heals
(the navigation asks an unanswered memory/query again and waits for the parts of a frame
that a dead node owed it; a restarted memory loads its database, a restarted mapping
rebuilds its map from the next frames).

What each kill is checked for:

- memory: every entry in the mission's copy of the memory (what the node had published
  and the client had applied) is in the database the restarted node loads (commit, then
  publish); the database is read between the kill and the restart. An entry whose removal
  the killed node had published too (a change still in flight when the status came) is
  rightly gone;
- mapping: a map newer than the last one before the kill arrives afterwards, with known
  cells (rebuilt);
- every node but the killed ones keeps its process (same PID, alive) to the end.

Victims are the nodes whose restart the graph heals mid-goal. The simulator and the
navigation are not among them: the simulator holds the episode (a restarted one has lost
the robot's pose and the world), the navigation the goal in flight.
"""

from __future__ import annotations

import os
import signal
from collections import Counter
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from oval_ros.memory.persistence import MemoryDB
from oval_ros.mission.cli import mission_graph, parse_args
from oval_ros.mission.graph import NodeGraph, ros_environment
from sim_bridge.labeller import evaluation_category_of

if TYPE_CHECKING:
    from oval_interfaces.msg import MemoryEntryArray, NavigationStatus

    from oval_ros.mission.client import GoalRecord, MissionClient

VICTIMS = ("auto_labeller", "mapping", "memory")
# A planned kill comes after this many statuses of its goal, at least and at most.
FIRST_STATUS, LAST_STATUS = 2, 30


@dataclass(frozen=True)
class Kill:
    """SIGKILL ``node`` at the ``status``-th status of goal ``goal`` (0-based), or at the
    goal's end should it end first, and start it again."""

    node: str
    goal: int
    status: int


def plan_kills(seed: int, goals: int, kills: int,
               victims: tuple[str, ...] = VICTIMS) -> list[Kill]:
    """``kills`` seeded kills over ``goals`` goals, in the order they fire."""
    if kills and goals < 1:
        raise ValueError("kills need at least one goal")
    rng = np.random.default_rng(seed)
    plan = [Kill(str(rng.choice(victims)), int(rng.integers(goals)),
                 int(rng.integers(FIRST_STATUS, LAST_STATUS + 1))) for _ in range(kills)]
    return sorted(plan, key=lambda k: (k.goal, k.status))


@dataclass
class KillRecord:
    """What one kill found."""

    kill: Kill
    at_status: int  # statuses of the goal seen when it fired
    published: int = 0  # memory: entries in the mission's copy at the kill
    missing: list[int] = field(default_factory=list)  # memory: published ids not stored
    session: int | None = None  # memory: the killed process's session
    map_stamp: int = -1  # mapping: stamp of the last map before the kill (ns)
    rebuilt_cells: int = -1  # mapping: known cells of the first newer map (-1: none yet)


@dataclass
class ChaosResult:
    """A run: its goals, its kills, the nodes that changed process without being killed,
    and the error that ended it early ('' = none)."""

    records: list[GoalRecord]
    kills: list[KillRecord]
    changed_pids: list[str]
    error: str = ""

    @property
    def success_rate(self) -> float:
        """Successes over goals run."""
        return sum(r.success for r in self.records) / max(len(self.records), 1)

    @property
    def mean_spl(self) -> float:
        """Mean SPL over goals run."""
        return sum(r.spl for r in self.records) / max(len(self.records), 1)

    def problems(self, goals: int) -> list[str]:
        """What breaks the targets other than SR (an empty list: none)."""
        out = [f"error: {self.error}"] if self.error else []
        if len(self.records) != goals:
            out.append(f"{len(self.records)} of {goals} goals completed")
        out += [f"{n} changed process without being killed" for n in self.changed_pids]
        for k in self.kills:
            if k.missing:
                out.append(f"{k.kill}: published entries not in the database {k.missing}")
            if k.kill.node == "mapping" and k.rebuilt_cells <= 0:
                out.append(f"{k.kill}: no map rebuilt after the kill")
        return out


def lifelong_goals(world_categories: list[str], count: int, seed: int) -> list[str]:
    """``count`` goals drawn (seeded) from the categories of the floor's objects."""
    rng = np.random.default_rng(seed)
    return [str(c) for c in rng.choice(sorted(set(world_categories)), size=count)]


class _Chaos:
    """The kills of one run, fired from the mission client's status stream."""

    def __init__(self, graph: NodeGraph, client: MissionClient, plan: list[Kill],
                 db: Path, scene_key: str, say: Callable[[str], None]) -> None:
        from oval_interfaces.msg import MemoryEntryArray, NavigationStatus

        from oval_ros import qos

        self.graph, self.client, self.db, self.scene_key, self.say = (
            graph, client, db, scene_key, say)
        self.pending = list(plan)
        self.records: list[KillRecord] = []
        self.goal: tuple[int, GoalRecord] | None = None
        self.counts: Counter[str] = Counter()
        self.removed: dict[int, set[int]] = {}  # ids each memory session published removed
        client.node.create_subscription(NavigationStatus, "navigation/status",
                                        self._on_status, qos.LATCHED)
        client.node.create_subscription(MemoryEntryArray, "memory/changes",
                                        self._on_changes, qos.CHANGES)

    def _on_changes(self, msg: MemoryEntryArray) -> None:
        self.removed.setdefault(int(msg.session), set()).update(int(i) for i in
                                                                msg.removed_ids)

    def _on_status(self, msg: NavigationStatus) -> None:
        self.counts[msg.goal_id] += 1
        if self.goal is not None and msg.goal_id == self.goal[1].goal_id:
            self.fire(self.counts[msg.goal_id], end=False)

    def fire(self, seen: int, end: bool) -> None:
        """Fire the current goal's kills due at ``seen`` statuses (all of them at its
        ``end``)."""
        assert self.goal is not None
        index = self.goal[0]
        while self.pending and self.pending[0].goal == index and (
                end or seen >= self.pending[0].status):
            self._kill(self.pending.pop(0), seen)

    def _kill(self, kill: Kill, seen: int) -> None:
        record = KillRecord(kill, seen)
        client, proc = self.client, self.graph.procs[kill.node]
        copy = set(client.memory.entries)  # applied by the client: published
        if client.maps:
            record.map_stamp = _stamp_ns(client.maps[-1])
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        if kill.node == "memory":
            db = MemoryDB(self.db)  # what the restarted node will load
            stored = {e.id for e in db.load_scene(self.scene_key)}
            db.close()
            record.published, record.missing = len(copy), sorted(copy - stored)
            record.session = client.memory.session
        self.graph.restart(kill.node)
        self.records.append(record)
        self.say(f"  killed and restarted {kill.node} at status {seen} of goal "
                 f"{kill.goal + 1}" + (f": {len(copy)} published entries, missing from "
                                       f"the database {record.missing}"
                                       if kill.node == "memory" else ""))

    def settle(self) -> None:
        """After a goal: a mapping kill's map is rebuilt once a newer map with known cells
        came; a memory kill's missing entries are those whose removal never came."""
        last = self.client.maps[-1] if self.client.maps else None
        for record in self.records:
            if record.session is not None:
                gone = self.removed.get(record.session, set())
                record.missing = [i for i in record.missing if i not in gone]
            if last is not None and record.kill.node == "mapping" and \
                    record.rebuilt_cells < 0 and _stamp_ns(last) > record.map_stamp:
                record.rebuilt_cells = int(np.count_nonzero(np.asarray(last.data) >= 0))


def _stamp_ns(msg: object) -> int:
    stamp = msg.header.stamp  # type: ignore[attr-defined]
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


@contextmanager
def mission_session(work: Path, seed: int, domain_id: int,
                    world_seed: int = 4, floor: int = 0, resolution: str = "320x240",
                    max_steps: int = 500) -> Iterator[tuple[NodeGraph, MissionClient,
                                                            Mapping[str, Any]]]:
    """The mission's graph started in ``work`` and its client ready: (graph, client, the
    memory node's parameters); both are stopped on the way out.

    The caller's process talks on ``domain_id`` (``ROS_DOMAIN_ID`` is set to it here:
    rclpy reads it from the environment)."""
    work.mkdir(parents=True, exist_ok=True)
    args = parse_args(["--world-seed", str(world_seed), "--floor", str(floor),
                       "--seed", str(seed),
                       "--resolution", resolution, "--max-steps", str(max_steps),
                       "--domain-id", str(domain_id)])
    os.environ["ROS_DOMAIN_ID"] = str(domain_id)
    # Imported here, as oval_mission does: rclpy reads the environment at initialisation.
    from oval_ros.mission.client import MissionClient

    specs = mission_graph(args, work)
    memory = next(s for s in specs if s.name == "memory").parameters
    graph = NodeGraph(ros_environment(domain_id, work / "ros_log"), work / "logs", specs)
    client = None
    try:
        graph.start()
        client = MissionClient()
        client.wait_ready(180.0)
        yield graph, client, memory
    finally:
        if client is not None:
            client.close()
        graph.stop()


def run_chaos(work: Path, goals: list[str], seed: int, plan: list[Kill], domain_id: int,
              world_seed: int = 4, floor: int = 0, resolution: str = "320x240",
              max_steps: int = 500, goal_timeout: float = 900.0,
              say: Callable[[str], None] = print) -> ChaosResult:
    """One lifelong run of ``goals`` on the mission's graph with the kills of ``plan``
    (on ``domain_id``, see :func:`mission_session`)."""
    from oval_ros.mission.client import GoalRecord, MissionError

    records: list[GoalRecord] = []
    chaos: _Chaos | None = None
    error = ""
    changed: list[str] = []
    try:
        with mission_session(work, seed, domain_id, world_seed, floor, resolution,
                             max_steps) as (graph, client, memory):
            pids = {name: p.pid for name, p in graph.procs.items()}
            chaos = _Chaos(graph, client, plan, Path(str(memory["db_path"])),
                           str(memory["scene_key"]), say)
            group = f"world{world_seed}-floor{floor}"
            for i, goal in enumerate(goals):
                if i == 0:
                    client.start_group(world_seed, floor, 180.0)
                else:
                    client.continue_group(180.0)
                record = GoalRecord(i, goal, evaluation_category_of(goal))
                chaos.goal = (i, record)
                client.run_goal(record, group, goal_timeout)
                chaos.fire(chaos.counts[record.goal_id], end=True)
                chaos.settle()
                records.append(record)
                say(f"goal {i + 1} {goal!r}: {record.outcome} success={record.success} "
                    f"steps={record.steps} SPL={record.spl:.3f} ({record.seconds:.0f} s)")
            killed = {k.node for k in plan}
            changed = sorted(n for n, pid in pids.items() if n not in killed and (
                graph.procs[n].pid != pid or graph.procs[n].poll() is not None))
    except MissionError as err:
        error = str(err)
    return ChaosResult(records, chaos.records if chaos else [], changed, error)


def format_result(name: str, result: ChaosResult) -> str:
    """One line: SR, SPL, goals and kills of a run."""
    return (f"{name}: SR {result.success_rate:.2f} ({sum(r.success for r in result.records)}"
            f"/{len(result.records)}), mean SPL {result.mean_spl:.3f}, kills "
            f"{len(result.kills)}"
            + (f", error: {result.error}" if result.error else ""))
