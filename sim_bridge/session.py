"""The bridge's state without ROS: which world is loaded, where the robot is, sim time.

The node only converts what this returns into messages, so its rules (what is refused, when
time advances) are unit-testable and shared with the benchmark's bare-rate comparison.

Two modes: "stepped" (discrete actions through :meth:`SimSession.step`, one ``step_duration``
of sim time each) and "cmd_vel" (a :class:`sim_bridge.drive.Drive` moved by velocity
commands, one physics period of sim time per :meth:`SimSession.tick`).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

from oval_ros.actions import Action
from sim_bridge.drive import Drive, DriveConfig, TickResult
from sim_bridge.episodes import Episode, generate_objectnav_episodes, load_dataset, load_world
from sim_bridge.ground_truth import floor_ground_truth, is_success
from sim_bridge.simulator import Observation, SimConfig, Simulator, StepResult
from sim_bridge.world import World
from sim_bridge.world_generator import generate_world

# Generated worlds kept per session: a refused or repeated reset of a recent world costs no
# regeneration (~0.2 s to several s each), so a flood of bad resets cannot stall the bridge.
WORLD_CACHE_SIZE = 4


@dataclass(frozen=True)
class StopEvaluation:
    """Ground truth for a STOP at the robot's current pose (evaluation only)."""

    within_success_distance: bool
    geodesic_distance: float
    path_length: float


class SimSession:
    """One simulator at a time; every refusal raises ValueError/RuntimeError unchanged."""

    def __init__(
        self, config: SimConfig, step_duration: float, world: World | None = None,
        drive: DriveConfig | None = None,
    ) -> None:
        if not step_duration > 0.0:
            raise ValueError("step_duration must be > 0")
        self.config = config
        self.step_duration = step_duration
        # With a drive config the session is in cmd_vel mode: a tick is one physics period.
        self.drive: Drive | None = Drive(drive) if drive is not None else None
        self._step_ns = drive.period_ns if drive is not None else round(step_duration * 1e9)
        # With a world the simulator is built now (the robot is placed by start_in).
        self.sim: Simulator | None = Simulator(world, config) if world is not None else None
        self.episode: Episode | None = None
        self.step_count = 0
        # Sim time never goes back, also across resets, so stamps stay unique.
        self._ticks = 0
        self._worlds: OrderedDict[int, World] = OrderedDict()

    @property
    def mode(self) -> str:
        """"stepped" (discrete actions) or "cmd_vel" (velocity commands)."""
        return "stepped" if self.drive is None else "cmd_vel"

    @property
    def loaded(self) -> bool:
        """Whether a world is loaded and the robot placed."""
        return self.sim is not None

    @property
    def world(self) -> World:
        """The loaded world (RuntimeError before a reset)."""
        return self._require().world

    @property
    def stamp_ns(self) -> int:
        """Sim time of the newest frame in integer nanoseconds (the frame's stamp)."""
        return self._ticks * self._step_ns

    @property
    def time(self) -> float:
        """Sim time in seconds of the newest frame."""
        return self.stamp_ns * 1e-9

    def _require(self) -> Simulator:
        if self.sim is None:
            raise RuntimeError("no world loaded: call reset first")
        return self.sim

    def start_in(
        self, world: World, start: tuple[float, float, float], floor: int
    ) -> None:
        """Load ``world`` (reused when unchanged) with the robot at ``start`` (x, y, yaw)."""
        self._place(world, start, floor)
        self._started(None)

    def restart_here(self) -> None:
        """Restart the episode at the robot's exact current pose (lifelong continuation)."""
        sim = self._require()
        pose = sim.pose
        self.start_in(sim.world, (pose.x, pose.y, pose.yaw), pose.floor)

    def _place(self, world: World, start: tuple[float, float, float], floor: int) -> None:
        """Load ``world`` (reusing the current one if equal) and put the robot at ``start``;
        on a refused pose the previous world and pose stay as they were."""
        same = self.sim is not None and self.sim.world.content_hash() == world.content_hash()
        sim = self.sim if same and self.sim is not None else Simulator(world, self.config)
        try:
            sim.reset(start[0], start[1], start[2], floor)
        except ValueError:
            if sim is not self.sim:
                sim.close()
            raise
        if sim is not self.sim:
            if self.sim is not None:
                self.sim.close()
            self.sim = sim

    def generate(self, world_seed: int) -> World:
        """:func:`generate_world` of ``world_seed``, from the cache of recent worlds."""
        world = self._worlds.pop(world_seed, None)
        if world is None:
            world = generate_world(world_seed)
        self._worlds[world_seed] = world
        while len(self._worlds) > WORLD_CACHE_SIZE:
            self._worlds.popitem(last=False)
        return world

    def reset_episode(self, episode_file: str, episode_id: str) -> Episode | None:
        """Load an episode of a dataset file: its world and start pose. Anything wrong with
        the file or the episode raises ValueError (or OSError from reading it)."""
        path = Path(episode_file)
        if not path.is_file():
            raise ValueError(f"episode file {_short(episode_file)} does not exist")
        dataset = load_dataset(path)
        episodes = {e.episode_id: e for g in dataset.groups for e in g.episodes}
        if episode_id not in episodes:
            raise ValueError(f"episode {_short(episode_id)} is not in {_short(episode_file)}")
        episode = episodes[episode_id]
        ref = next((w for w in dataset.worlds if w.name == episode.scene), None)
        if ref is None:
            raise ValueError(f"episode {_short(episode_id)} names scene "
                             f"{_short(episode.scene)}, which the file's worlds lack")
        start = (episode.start_xyz[0], episode.start_xyz[1], episode.start_yaw)
        self._place(load_world(ref, self.generate), start, episode.floor)
        return self._started(episode)

    def reset_world(
        self, world_seed: int, floor: int, start: tuple[float, float, float] | None
    ) -> None:
        """Load a generated world; without ``start`` the robot goes to a seeded free spot."""
        world = self.generate(world_seed)
        if floor not in {f.index for f in world.floors}:
            raise ValueError(f"world {world_seed} has no floor {floor}")
        if start is None:
            start = default_start(world, floor, world_seed)
        if not all(math.isfinite(v) for v in start):
            raise ValueError("start pose must be finite")
        self._place(world, start, floor)
        self._started(None)

    def _started(self, episode: Episode | None) -> Episode | None:
        self.episode = episode
        self.step_count = 0
        self._ticks += 1
        if self.drive is not None:  # a reset also stops the base
            self.drive.reset(self._require().pose)
        return episode

    def step(self, action: int) -> StepResult:
        """Apply an action code; unknown codes, steps before a reset and steps in cmd_vel
        mode are refused."""
        if self.drive is not None:
            raise RuntimeError("sim_bridge runs in cmd_vel mode: drive it through cmd_vel")
        sim = self._require()
        try:
            act = Action(int(action))
        except ValueError:
            raise ValueError(f"unknown action code {action}; valid: "
                             f"{', '.join(f'{a.value}={a.name}' for a in Action)}") from None
        result = sim.step(act)
        self.step_count += 1
        self._ticks += 1
        return result

    def _require_drive(self) -> Drive:
        if self.drive is None:
            raise RuntimeError("sim_bridge runs in stepped mode: drive it through sim/step")
        return self.drive

    def command(self, linear: float, angular: float, now: float) -> tuple[float, float]:
        """cmd_vel mode: set the velocity command received at monotonic ``now`` (s);
        returns it as clamped. Non-finite values are refused with ValueError."""
        return self._require_drive().command(linear, angular, now)

    def tick(self, now: float) -> TickResult:
        """cmd_vel mode: one physics period of motion and of sim time."""
        drive = self._require_drive()
        result = drive.tick(self._require(), now)
        self._ticks += 1
        return result

    def observe(self) -> Observation:
        """Render the current frame."""
        return self._require().observe()

    def evaluate_stop(self, category: str) -> StopEvaluation:
        """Would a STOP here succeed for ``category``? Ground truth: evaluator use only."""
        sim = self._require()
        pose = sim.pose
        world = sim.world
        if category not in world.categories():
            raise ValueError(f"category {category!r} is not in this world")
        within = is_success(world, category, pose.floor, pose.x, pose.y)
        geodesic = floor_ground_truth(world, pose.floor).path_length_from(category, pose.x, pose.y)
        return StopEvaluation(within, geodesic, sim.path_length)


def _short(text: str, limit: int = 80) -> str:
    """``text`` quoted for a message, cut to ``limit`` characters (requests may be huge)."""
    return repr(text if len(text) <= limit else text[:limit] + "...")


def default_start(world: World, floor: int, seed: int) -> tuple[float, float, float]:
    """A seeded free, reachable start (x, y, yaw) on ``floor``: where ``sim/reset`` without a
    start pose puts the robot (the start of a seeded episode of that floor)."""
    for episode in generate_objectnav_episodes(world, 8, seed):
        if episode.floor == floor:
            return (episode.start_xyz[0], episode.start_xyz[1], episode.start_yaw)
    raise ValueError(f"no free start found on floor {floor} of world {world.name}")

