"""Episode execution on the in-process harness, with per-module timing and evaluation.

:class:`BenchSystem` is :class:`~oval_ros.benchmark.inprocess.InProcessSystem` plus what
the benchmark needs around it, none of which changes the harness's per-step code: the
simulator's, labeller's, map's and memory's entry points are wrapped with
``time.perf_counter`` stopwatches (the agent's decision time is the episode's remainder);
the rendered segmentation tells the evaluator whether the goal was ever in view; and the
method switches the harness has no field for (closed vocabulary, no synonyms, memory
emptied per goal) are applied here.
"""

from __future__ import annotations

import math
import random
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from oval_ros.benchmark.inprocess import EpisodeResult, InProcessSystem, SystemConfig
from oval_ros.benchmark.memory_quality import (
    EntryView,
    MemoryQuality,
    memory_quality,
    seen_pixels,
    wrong_candidates,
)
from oval_ros.benchmark.methods import (
    EVERY_COMPONENT,
    MethodConfig,
    apply_overrides,
    method_config,
)
from oval_ros.benchmark.metrics import failure_cause
from oval_ros.benchmark.pictures import PictureRequest, save_failure_picture
from oval_ros.benchmark.records import TIMED_MODULES, EpisodeRecord
from oval_ros.detections import Detection
from oval_ros.goals.concepts import LabelConcepts
from oval_ros.goals.labels import normalise_label
from oval_ros.goals.synonyms import (
    LexiconLayer,
    SynonymProvider,
    SynonymResult,
    WordNetLayer,
)
from oval_ros.goals.wordings import load_wordings, wording_for
from oval_ros.navigation.agent import AgentConfig
from oval_ros.navigation.lifelong import LifelongState
from oval_ros.navigation.percept import Candidate, EndReason, TargetKind
from sim_bridge.episodes import Episode, Group, WorldRef, load_world
from sim_bridge.ground_truth import floor_ground_truth, is_success
from sim_bridge.labeller import (
    AutoLabeller,
    InstanceInfo,
    LabellerConfig,
    Vocabulary,
    load_vocabulary,
)
from sim_bridge.simulator import Observation, SimConfig
from sim_bridge.world import ObjectInstance, World

LIFELONG = "lifelong"
STANDARD = "standard"
SETTINGS: tuple[str, ...] = (LIFELONG, STANDARD)


class ClosedSetLabeller(AutoLabeller):
    """The auto-labeller with every label outside a closed category list dropped (what a
    closed-set detector reports); labels are compared after memory normalisation."""

    def __init__(self, vocabulary: Vocabulary, config: LabellerConfig, seed: int,
                 categories: Sequence[str]) -> None:
        super().__init__(vocabulary, config, seed)
        self.categories = frozenset(normalise_label(c) for c in categories)

    def label(
        self,
        seg: NDArray[np.int32],
        depth: NDArray[np.float32],
        instances: dict[int, InstanceInfo],  # type: ignore[override]
        frame_key: int | None = None,
    ) -> list[Detection]:
        """The parent's detections whose normalised label is one of ``categories``."""
        out = super().label(seg, depth, instances, frame_key)
        return [d for d in out if normalise_label(d.label) in self.categories]


class GoalOnlySynonyms(SynonymProvider):
    """A synonym provider that answers none (the goal is queried alone)."""

    def expand(self, goal: str) -> SynonymResult:
        """The normalised goal with no synonyms."""
        return SynonymResult(normalise_label(goal), (), ())


def worker_wordnet() -> WordNetLayer:
    """The WordNet layer of a run that uses it: a worker without the data refuses the task
    rather than resolve goals differently from the others."""
    layer = WordNetLayer()
    if not layer.available():
        raise RuntimeError(f"this run uses WordNet, but this worker cannot read its data "
                           f"({layer.path}); reinstall oval_ros (./scripts/setup.sh)")
    return layer


class BenchSystem(InProcessSystem):
    """The harness plus timing, goal-visibility tracking and the benchmark's switches."""

    def __init__(
        self,
        world: World,
        config: MethodConfig,
        seed: int,
        vocabulary: Vocabulary | None = None,
        lexicon: Path | None = None,
        wordnet: bool = False,
    ) -> None:
        super().__init__(world, config.system, seed)
        self.switches = config.bench
        vocab = vocabulary or self.labeller.vocabulary
        closed = config.bench.closed_vocabulary
        if closed is not None:
            self.labeller = ClosedSetLabeller(vocab, config.system.labeller, seed, closed)
        elif vocabulary is not None:
            self.labeller = AutoLabeller(vocab, config.system.labeller, seed)
        if not config.bench.use_synonyms:
            self.use_synonyms(GoalOnlySynonyms())
        elif lexicon is not None or wordnet:
            self.use_synonyms(SynonymProvider(LexiconLayer(lexicon) if lexicon else None,
                                              [worker_wordnet()] if wordnet else []))
            self.memory.concepts = LabelConcepts(self.synonyms.lexicon)
        self.min_visible_pixels = config.system.labeller.min_pixels
        self.timing: dict[str, float] = dict.fromkeys(TIMED_MODULES, 0.0)
        self.goal_seen_frame = -1
        self._frame = 0
        self._goal_ids: NDArray[np.int64] = np.zeros(0, np.int64)
        # Evaluator: most pixels each instance covered in one frame (index = instance id).
        self.max_pixels: NDArray[np.int64] = np.zeros(0, np.int64)
        # What was seen is forgotten with the memory (a new group, or a baseline's reset).
        self.lifelong = LifelongState(config.system.lifelong, [
            self.omap.clear, self.memory.clear_scene, self._forget_seen])
        self._instrument(self.sim, "observe", "render", self._after_observe)
        self._instrument(self.sim, "step", "sim_step")
        self._instrument(self.labeller, "label", "labeller")
        self._instrument(self.omap, "integrate", "mapping")
        self._instrument(self.memory, "insert_detections", "memory")
        # Evaluator: the candidates the agent's goal queries return (first return judged).
        self.returned: dict[int, bool] = {}
        self._goal = ""
        self._wrap_candidates()

    def __enter__(self) -> BenchSystem:
        return self

    def _instrument(self, target: object, method: str, module: str,
                    after: Callable[[Any], None] | None = None) -> None:
        """Replace ``target.method`` by a stopwatch around it (``after`` sees the result,
        outside the measured time)."""
        original = getattr(target, method)

        def timed(*args: Any, **kwargs: Any) -> Any:
            t0 = time.perf_counter()
            out = original(*args, **kwargs)
            self.timing[module] += time.perf_counter() - t0
            if after is not None:
                after(out)
            return out

        setattr(target, method, timed)

    def _wrap_candidates(self) -> None:
        original = self.view.candidates

        def judged(terms: Sequence[str], preferences: Sequence[str] = ()) -> list[Candidate]:
            out = original(terms, preferences)
            new = [EntryView(c.id, c.label, c.position) for c in out if c.id not in self.returned]
            if new:
                objects = self.floor_objects()
                for e in new:
                    self.returned[e.id] = wrong_candidates([e], self._goal, objects) == 1
            return out

        self.view.candidates = judged  # type: ignore[method-assign]

    def floor_objects(self) -> list[ObjectInstance]:
        """Ground truth: the instances on the robot's floor."""
        floor = self.sim.pose.floor
        return [o for o in self.world.objects if o.floor == floor]

    def memory_quality(self) -> MemoryQuality:
        """Evaluator: the memory's quality now (see oval_ros.benchmark.memory_quality)."""
        entries = [EntryView(e.id, e.label, (float(e.position[0]), float(e.position[1]),
                                             float(e.position[2])))
                   for e in self.memory.entries()]
        cfg = self.config.sim
        return memory_quality(entries, self.floor_objects(),
                              dict(enumerate(self.max_pixels.tolist())), cfg.width * cfg.height)

    def _forget_seen(self) -> None:
        self.max_pixels = np.zeros(0, np.int64)

    def _after_observe(self, obs: Observation) -> None:
        """Evaluator: was an instance of the goal visible (>= min_pixels) in this frame, and
        how much of every instance did it show?"""
        self.max_pixels = seen_pixels(self.max_pixels, obs.seg)
        if self.goal_seen_frame < 0 and self._goal_ids.size:
            if int(np.isin(obs.seg, self._goal_ids).sum()) >= self.min_visible_pixels:
                self.goal_seen_frame = self._frame
        self._frame += 1

    def run_episode(
        self,
        goal: str,
        group: str,
        start: tuple[float, float, float] | None = None,
        floor: int = 0,
        typed: str | None = None,
    ) -> EpisodeResult:
        """The harness's episode with the timers and the visibility tracker reset first;
        ``goal`` is the category the evaluator judges, ``typed`` what the robot is told
        (default: the category's name)."""
        if self.switches.reset_memory_each_goal:
            self.memory.clear_scene()
            self.lifelong.tried_candidates.clear()
            self._forget_seen()
        self._goal_ids = np.array([o.instance_id for o in self.world.objects_of(goal)],
                                  dtype=np.int64)
        self.goal_seen_frame = -1
        self._frame = 0
        self.timing = dict.fromkeys(TIMED_MODULES, 0.0)
        self.returned = {}
        self._goal = goal
        # The evaluator's geodesic field is computed outside the timed loop.
        fl = floor if start is not None else self.sim.pose.floor
        floor_ground_truth(self.world, fl).distance_to_goal(goal)
        t0 = time.perf_counter()
        result = super().run_episode(goal, group, start, floor, typed)
        total = time.perf_counter() - t0
        measured = sum(v for k, v in self.timing.items() if k != "agent")
        self.timing["agent"] = max(0.0, total - measured)
        return result


@dataclass(frozen=True)
class RunSettings:
    """What every method of one benchmark run shares."""

    seed: int = 0
    width: int = 160
    height: int = 120
    max_steps: int = 500
    noise: float = 1.0
    vocabulary: str | None = None
    lexicon: str | None = None
    # A goal-wording set (oval_ros/goals/wordings.py): each episode's goal is typed as a
    # random wording of its category (seeded by episode, the same for every method).
    goal_wordings: str | None = None
    # The WordNet layer for goals the lexicon does not know, as the memory node's default
    # (use_wordnet) where its data is installed; the head decides, so every worker agrees.
    wordnet: bool = False

    def base_config(self) -> MethodConfig:
        """The common configuration the methods' overrides apply to: every component on."""
        return apply_overrides(MethodConfig(system=SystemConfig(
            sim=SimConfig(width=self.width, height=self.height),
            labeller=LabellerConfig(noise_scale=self.noise),
            agent=AgentConfig(max_steps=self.max_steps),
        )), EVERY_COMPONENT)


@dataclass(frozen=True)
class GroupTask:
    """One method on one episode group in one setting: the unit a worker takes."""

    method: str
    setting: str
    group_index: int
    group: Group
    world: WorldRef
    settings: RunSettings
    pictures: PictureRequest | None = None

    @property
    def episodes(self) -> int:
        """How many episodes the task runs."""
        return len(self.group.episodes)


def stream_seed(*keys: int) -> int:
    """A 63-bit seed derived from integer keys (seed, group, episode) by SeedSequence; the
    key count is appended because SeedSequence ignores trailing zeros ((1, 2) == (1, 2, 0))."""
    entropy = [*keys, len(keys)]
    return int(np.random.SeedSequence(entropy).generate_state(2, np.uint64)[0] >> 1)


def _start(ep: Episode) -> tuple[float, float, float]:
    return (ep.start_xyz[0], ep.start_xyz[1], ep.start_yaw)


def _record(task: GroupTask, ep: Episode, goal_index: int, start: tuple[float, float, float],
            fresh: bool, system: BenchSystem, result: EpisodeResult, typed: str
            ) -> EpisodeRecord:
    world = system.world
    floor = system.sim.pose.floor
    seen = system.goal_seen_frame >= 0
    reached = any(is_success(world, ep.goal_category, floor, x, y)
                  for x, y in dict.fromkeys(result.trajectory))
    out = result.outcome
    ex, ey = result.trajectory[-1]
    target = out.final_target
    label = target.label if target is not None and target.kind is TargetKind.CANDIDATE else ""
    check = result.verifications[-1] if out.reason is EndReason.VERIFIED else None
    q = system.memory_quality()

    def defined(x: float) -> float | None:
        return None if math.isnan(x) else x

    return EpisodeRecord(
        method=task.method, setting=task.setting, episode_id=ep.episode_id, scene=ep.scene,
        group_index=task.group_index, goal_index=goal_index, goal=ep.goal_category,
        goal_text=typed, starts_fresh=fresh, floor=floor, start_x=start[0], start_y=start[1],
        start_yaw=start[2], end_x=ex, end_y=ey,
        success=result.success, stopped=out.stopped, spl=result.spl, shortest=result.shortest,
        path_length=result.path_length, steps=result.steps, end_reason=out.reason.value,
        failure=failure_cause(result.success, out.stopped, seen, reached), goal_seen=seen,
        first_seen_step=system.goal_seen_frame, reached_goal_region=reached,
        memory_used=out.memory_used, candidates_tried=out.candidates_tried,
        frontiers_tried=out.frontiers_tried, target_label=label,
        stop_phi=None if check is None else check.phi,
        stop_confidence=None if check is None else check.confidence,
        mem_entries=q.entries, mem_seen_objects=q.seen_objects,
        mem_entries_per_seen_object=defined(q.entries_per_seen_object),
        mem_entries_per_matched_object=defined(q.entries_per_matched_object),
        mem_label_purity=defined(q.label_purity), mem_recall=defined(q.recall),
        mem_phantoms=q.phantoms, candidates_returned=len(system.returned),
        wrong_candidates=sum(system.returned.values()),
        timing=dict(system.timing),
    )


def _picture(task: GroupTask, world: World, result: EpisodeResult, record: EpisodeRecord
             ) -> None:
    if task.pictures is not None:
        save_failure_picture(task.pictures, world, result, record)


def run_group_task(task: GroupTask) -> list[EpisodeRecord]:
    """Run one task. Lifelong: one system for the group (map and memory carry over, each
    later goal starts where the previous ended). Standard: a fresh system per episode at
    its own start. Seeds come from (seed, group) and (seed, group, episode) only."""
    s = task.settings
    config = method_config(task.method, s.base_config())
    vocabulary = load_vocabulary(s.vocabulary) if s.vocabulary else None
    lexicon = Path(s.lexicon) if s.lexicon else None
    world = load_world(task.world)
    wordings = load_wordings(Path(s.goal_wordings)) if s.goal_wordings else None

    def typed(i: int, ep: Episode) -> str:
        if wordings is None:
            return ""
        rng = random.Random(stream_seed(s.seed, task.group_index, i, 1))
        return wording_for(ep.goal_category, wordings, rng)

    records: list[EpisodeRecord] = []
    if task.setting == LIFELONG:
        key = f"{task.group.scene}@{task.group.floor_z:g}"
        seed = stream_seed(s.seed, task.group_index)
        with BenchSystem(world, config, seed, vocabulary, lexicon,
                         s.wordnet) as system:
            for i, ep in enumerate(task.group.episodes):
                if i == 0:
                    start = _start(ep)
                    result = system.run_episode(ep.goal_category, key, start, ep.floor,
                                                typed(i, ep) or None)
                else:  # where the previous goal ended
                    pose = system.sim.pose
                    start = (pose.x, pose.y, pose.yaw)
                    result = system.run_episode(ep.goal_category, key,
                                                typed=typed(i, ep) or None)
                records.append(_record(task, ep, i, start, i == 0, system, result,
                                       typed(i, ep)))
                _picture(task, world, result, records[-1])
    elif task.setting == STANDARD:
        for i, ep in enumerate(task.group.episodes):
            seed = stream_seed(s.seed, task.group_index, i)
            with BenchSystem(world, config, seed, vocabulary, lexicon,
                             s.wordnet) as system:
                result = system.run_episode(ep.goal_category, ep.episode_id, _start(ep),
                                            ep.floor, typed(i, ep) or None)
                records.append(_record(task, ep, i, _start(ep), True, system, result,
                                       typed(i, ep)))
                _picture(task, world, result, records[-1])
    else:
        raise ValueError(f"unknown setting {task.setting!r}; known: {', '.join(SETTINGS)}")
    return records


