"""The open-semantic memory: detections in, entries inserted or merged, queries out.

Pipeline per detection (paper §III-C): validation → label pre-processing (keyword
filter) → descriptors X (with the object's extent), H, C and crop → instance association
→ feature matching in the ambiguous band → insert or merge; each change is committed to
SQLite when the store has a database.

Association (:class:`~oval_ros.memory.matching.AssociationMode`): ``INSTANCE`` (default)
compares j with every entry near it, whatever their labels (labels are evidence, merged
into the entry's distribution); ``PAPER`` is the paper's rule, S_m screening among entries
whose top label equals j's.

Validation, each failure dropped and counted under a fixed reason in :attr:`dropped`:
score NaN/inf (``score_not_finite``) or outside [0, 1] (``score_out_of_range``); a
label refused by :class:`LabelPreprocessor` (its reason); a box with zero or negative
width/height (``box_zero_area``); a box partly outside the image is clipped to it (the
labeller's boxes may overhang the margin) and one with nothing left inside is dropped
(``box_outside``); no valid depth in the box (``no_depth``).

Inside one frame a detection is not matched with an entry that another detection of the
same frame created or updated (``exclude_same_frame``): two boxes in one image are two
objects. Entry ids come from a counter persisted with the database, so the same inputs
give the same ids in every run.

Commit, then publish: what the store shows (:meth:`MemoryStore.entries`,
:meth:`MemoryStore.take_changes`, queries) is what its database holds once a call returns.
Each insert, merge and removal is committed before the call returns (and before a node
publishes it); a commit that fails leaves the scene read back from the database (the
journal then says ``reset``) and the error raised, so a change that was never committed is
never shown.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from oval_ros.detections import Detection
from oval_ros.geometry import CameraIntrinsics, FloatArray
from oval_ros.goals.concepts import default_concepts
from oval_ros.goals.labels import LabelConfig, LabelPreprocessor
from oval_ros.memory.descriptors import (
    Box,
    DescriptorConfig,
    confidence,
    depth_at_box_centre,
    hsv_histogram,
    object_geometry,
)
from oval_ros.memory.entry import (
    EntryConfig,
    EvidenceConfig,
    MemoryEntry,
    make_crop,
    merge_entry,
    observation_weight,
    reject_terms,
)
from oval_ros.memory.features import FeatureConfig, FeatureMatcher, OpenCVMatcher
from oval_ros.memory.matching import (
    AssociationConfig,
    AssociationMode,
    Decision,
    MatchConfig,
    association_gate,
    association_score,
    occluded,
    scene_similarity,
    screen,
    similarity_score,
    sizes_compatible,
)
from oval_ros.memory.persistence import MemoryDB
from oval_ros.memory.query import LabelIndex, QueryConfig, QueryResult, labels_naming, query
from oval_ros.memory.spatial import SpatialGrid
from oval_ros.robot import DEFAULT_ROBOT

REASON_SCORE_NOT_FINITE = "score_not_finite"
REASON_SCORE_RANGE = "score_out_of_range"
REASON_ZERO_AREA = "box_zero_area"
REASON_OUTSIDE = "box_outside"
REASON_NO_DEPTH = "no_depth"


@dataclass(frozen=True)
class MemoryConfig:
    """Every tunable of the memory; ``use_feature_matching`` False makes the band "new"."""

    labels: LabelConfig = field(default_factory=LabelConfig)
    descriptors: DescriptorConfig = field(default_factory=DescriptorConfig)
    match: MatchConfig = field(default_factory=MatchConfig)
    association: AssociationConfig = field(default_factory=AssociationConfig)
    entry: EntryConfig = field(default_factory=EntryConfig)
    evidence: EvidenceConfig = field(default_factory=EvidenceConfig)
    query: QueryConfig = field(default_factory=QueryConfig)
    features: FeatureConfig = field(default_factory=FeatureConfig)
    use_feature_matching: bool = True
    exclude_same_frame: bool = True
    synchronous: str = "FULL"
    # Camera height above the floor (m): floor_z = camera z − this, so that floor points
    # around an object's base are left out of its position; None: floor unknown.
    camera_height: float | None = DEFAULT_ROBOT.camera.height


@dataclass(frozen=True)
class Frame:
    """The frame an observation comes from (for the association's occlusion test)."""

    depth: NDArray[np.floating]
    intrinsics: CameraIntrinsics
    t_map_optical: FloatArray


class Fate(Enum):
    """What became of one detection."""

    INSERTED = "inserted"
    MERGED = "merged"
    DROPPED = "dropped"


@dataclass(frozen=True)
class DetectionFate:
    """One detection's fate: the entry it created or merged into (None if dropped)."""

    fate: Fate
    entry_id: int | None
    reason: str


def clip_box(box: Box, width: int, height: int) -> Box:
    """The box intersected with the image [0, width) × [0, height)."""
    return (min(max(box[0], 0), width), min(max(box[1], 0), height),
            min(max(box[2], 0), width), min(max(box[3], 0), height))


@dataclass(frozen=True)
class MemoryChanges:
    """What changed in a store since the last :meth:`MemoryStore.take_changes`.

    ``reset``: the whole memory was replaced (a scene loaded or cleared): ``changed`` then
    holds every entry and ``removed`` is empty. Otherwise ``changed`` holds the entries
    inserted or updated (by id) and ``removed`` the ids that are gone.
    """

    reset: bool
    changed: tuple[MemoryEntry, ...]
    removed: tuple[int, ...]


class MemoryStore:
    """The memory model C = {S_i, I_i, X_i, H_i, C_i} of one scene/floor key."""

    def __init__(
        self,
        config: MemoryConfig | None = None,
        db_path: str | Path | None = None,
        scene_key: str = "default",
        matcher: FeatureMatcher | None = None,
        concepts: Callable[[str], str] | None = None,
    ) -> None:
        self.config = config or MemoryConfig()
        # label -> concept: S_i sums synonymous evidence (shipped lexicon unless given).
        self.concepts = concepts or default_concepts()
        self.preprocessor = LabelPreprocessor(self.config.labels)
        self.matcher: FeatureMatcher = matcher or OpenCVMatcher(self.config.features)
        self.db = MemoryDB(db_path, self.config.synchronous) if db_path is not None else None
        self.dropped: Counter[str] = Counter()
        self._entries: dict[int, MemoryEntry] = {}
        self._index = LabelIndex()
        self._grid = SpatialGrid()
        self._max_extent = 0.0
        # The change journal (take_changes): ids inserted or updated, ids removed, and
        # whether the whole memory was replaced since it was last taken.
        self._changed: set[int] = set()
        self._removed: set[int] = set()
        self._reset = True
        self._next_id = self.db.next_id() if self.db else 1
        self.scene_key = scene_key
        self.load_scene(scene_key)

    # --- scene management -------------------------------------------------------------
    def load_scene(self, scene_key: str) -> int:
        """Make ``scene_key`` current, with its entries from the database; returns count."""
        self.scene_key = scene_key
        self._forget_all()
        for e in self.db.load_scene(scene_key) if self.db else []:
            self._add(e)
        return len(self._entries)

    def save_scene(self) -> None:
        """Rewrite the current scene's stored entries from memory in one transaction.

        Every change is committed as it happens; this is the explicit checkpoint that a
        save service offers (and repairs a file whose rows were edited by hand).
        """
        if self.db is None:
            raise RuntimeError("memory has no database")
        self.db.save_scene(self.scene_key, self._entries.values())

    def clear_scene(self, scene_key: str | None = None) -> int:
        """Forget a scene (default: the current one) in the database and, if current, here."""
        key = scene_key or self.scene_key
        current = key == self.scene_key
        count = self.db.clear_scene(key) if self.db else (len(self._entries) if current else 0)
        if current:
            self._forget_all()
        return count

    def close(self) -> None:
        """Close the database."""
        if self.db:
            self.db.close()

    @contextmanager
    def _committed(self) -> Iterator[None]:
        """Changes made inside either are all committed or, when a commit fails (disk
        full, a PNG that does not encode), replaced by what the database holds: entries
        merged or discounted in memory before their failed commit must not be shown. The
        block's writes are one transaction: a failure keeps none of them."""
        try:
            if self.db is None:
                yield
            else:
                with self.db.batch():
                    yield
        except Exception:
            if self.db is not None:
                self._next_id = self.db.next_id()
                self.load_scene(self.scene_key)
            raise

    # --- entries ------------------------------------------------------------------------
    def take_changes(self) -> MemoryChanges:
        """The changes since the last call (the first call: a reset), journal emptied."""
        if self._reset:
            changes = MemoryChanges(True, tuple(self.entries()), ())
        else:
            changes = MemoryChanges(
                False, tuple(self._entries[i] for i in sorted(self._changed)),
                tuple(sorted(self._removed)))
        self._changed, self._removed, self._reset = set(), set(), False
        return changes

    def _touch(self, entry_id: int) -> None:
        self._changed.add(entry_id)
        self._removed.discard(entry_id)

    def _gone(self, entry_id: int) -> None:
        self._changed.discard(entry_id)
        self._removed.add(entry_id)

    def entries(self) -> list[MemoryEntry]:
        """The current scene's entries, by id."""
        return [self._entries[i] for i in sorted(self._entries)]

    @property
    def next_id(self) -> int:
        """The id the next inserted entry will get."""
        return self._next_id

    def get(self, entry_id: int) -> MemoryEntry | None:
        """One entry, or None."""
        return self._entries.get(entry_id)

    def remove(self, entry_id: int) -> bool:
        """Remove an entry (a user asked: the object is gone); False if unknown."""
        entry = self._entries.get(entry_id)
        if entry is None:
            return False
        if self.db:  # committed first: a failed delete leaves the entry shown and stored
            self.db.delete(entry_id)
        del self._entries[entry_id]
        self._index.remove_entry(entry)
        self._grid.remove(entry_id)
        self._gone(entry_id)
        return True

    def reject(self, entry_id: int, goal: str, synonyms: Iterable[str] = ()
               ) -> list[str] | None:
        """Verification failed here: "this entry is not a <goal>". The evidence of its
        labels naming the goal or a synonym is discounted (the object stays remembered).
        Returns those labels; None if the entry is unknown."""
        entry = self._entries.get(entry_id)
        if entry is None:
            return None
        names = labels_naming(goal, synonyms, self._index, self.preprocessor)
        discounted = sorted(names & set(entry.labels))
        with self._committed():
            for label in reject_terms(entry, discounted, self.config.evidence,
                                      self.concepts):
                self._index.remove(entry_id, label)
            self._touch(entry_id)
            if self.db:
                self.db.update(entry, 0)
        return discounted

    def labels(self) -> list[str]:
        """Every distinct label of the entries' evidence (sorted)."""
        return sorted(self._index.ids_by_label)

    def query(
        self, goal: str, synonyms: Iterable[str] = (), position: Sequence[float] | None = None,
        preferences: Sequence[str] = (),
    ) -> QueryResult:
        """Entries whose evidence mostly names the goal or a synonym, best first (those whose
        labels hold a ``preferences`` word first within a share step)."""
        return query(goal, synonyms, self._index, self._entries, self.preprocessor, position,
                     self.config.query, preferences)

    def _add(self, entry: MemoryEntry) -> None:
        self._entries[entry.id] = entry
        self._index.add_entry(entry)
        self._place(entry)
        self._touch(entry.id)

    def _place(self, entry: MemoryEntry) -> None:
        self._grid.put(entry.id, float(entry.position[0]), float(entry.position[1]))
        self._max_extent = max(self._max_extent, entry.extent)
        self._touch(entry.id)

    def _forget_all(self) -> None:
        self._entries.clear()
        self._index = LabelIndex()
        self._grid.clear()
        self._max_extent = 0.0
        self._changed, self._removed, self._reset = set(), set(), True

    # --- insertion ------------------------------------------------------------------------
    def insert_detections(
        self,
        rgb: NDArray[np.uint8],
        depth: NDArray[np.floating],
        intrinsics: CameraIntrinsics,
        t_map_optical: FloatArray,
        detections: Sequence[Detection],
        stamp: float,
    ) -> list[DetectionFate]:
        """Insert or merge each detection of one frame; one outcome per detection."""
        height, width = depth.shape
        if rgb.shape[:2] != (height, width) or (intrinsics.width, intrinsics.height) != (
            width, height
        ):
            raise ValueError("colour, depth and intrinsics sizes differ")
        scene_hist: NDArray[np.float32] | None = None
        touched: set[int] = set()
        frame = Frame(depth, intrinsics, t_map_optical)
        outcomes = []
        with self._committed():
            for det in detections:
                new = self._observation(rgb, depth, intrinsics, t_map_optical, det, stamp)
                if isinstance(new, str):
                    self.dropped[new] += 1
                    outcomes.append(DetectionFate(Fate.DROPPED, None, new))
                    continue
                if scene_hist is None:
                    scene_hist = hsv_histogram(rgb, self.config.descriptors.hist_bins)
                new.histogram = scene_hist
                new.views = [scene_hist]
                outcome = self._insert_or_merge(new, touched, frame)
                if outcome.entry_id is not None:
                    touched.add(outcome.entry_id)
                outcomes.append(outcome)
        return outcomes

    def _observation(
        self,
        rgb: NDArray[np.uint8],
        depth: NDArray[np.floating],
        intrinsics: CameraIntrinsics,
        t_map_optical: FloatArray,
        det: Detection,
        stamp: float,
    ) -> MemoryEntry | str:
        """Observation j as an unsaved entry (histogram filled later), or a drop reason."""
        if not math.isfinite(det.score):
            return REASON_SCORE_NOT_FINITE
        if not 0.0 <= det.score <= 1.0:
            return REASON_SCORE_RANGE
        check = self.preprocessor.check(det.label)
        if check.label is None:
            return check.reason or "label_refused"
        x0, y0, x1, y1 = det.box
        if x1 <= x0 or y1 <= y0:
            return REASON_ZERO_AREA
        box = clip_box(det.box, intrinsics.width, intrinsics.height)
        if box[2] <= box[0] or box[3] <= box[1]:
            return REASON_OUTSIDE
        cfg = self.config.descriptors
        d = depth_at_box_centre(depth, box, cfg.depth_window, cfg.inner_fraction)
        height = self.config.camera_height
        floor_z = None if height is None else float(t_map_optical[2, 3]) - height
        geometry = None if d is None else object_geometry(
            depth, box, intrinsics, t_map_optical, d, cfg.geometry, floor_z)
        if d is None or geometry is None:
            return REASON_NO_DEPTH
        crop = make_crop(rgb, box, self.config.entry.crop_max_side)
        sigma = cfg.sigma * intrinsics.width / cfg.sigma_reference_width
        c = confidence(box, d, (intrinsics.width, intrinsics.height), sigma)
        weight = observation_weight(det.score, c, self.config.evidence)
        return MemoryEntry(
            id=-1, label=check.label, position=geometry.position,
            histogram=np.zeros(0, np.float32), confidence=c,
            crops=[crop], first_seen=stamp, last_seen=stamp, observations=1,
            scene_key=self.scene_key, raw_label=det.label, crops_total=1,
            labels={check.label: weight}, extent=geometry.extent,
            extent_views=0 if geometry.truncated else 1, position_weight=weight,
        )

    def _insert_or_merge(self, new: MemoryEntry, touched: set[int], frame: Frame) -> DetectionFate:
        if self.config.association.mode is AssociationMode.PAPER:
            return self._paper_association(new, touched)
        return self._instance_association(new, touched, frame)

    def _pair(self, e: MemoryEntry, new: MemoryEntry, frame: Frame
              ) -> tuple[float, float, float] | None:
        """(distance, gate, association score) when ``new`` may be the object of entry
        ``e`` (within ``band_factor`` gates, sizes, scene and occlusion agree), else None."""
        acfg = self.config.association
        truncated = new.extent_views == 0
        gate = association_gate(e.extent, new.extent, truncated, acfg)
        # A cheap bound first (plain floats, a hair of slack): most neighbours are far.
        a, b = e.position, new.position
        reach = acfg.band_factor * gate * (1.0 + 1e-9)
        if any(abs(float(a[k]) - float(b[k])) > reach for k in range(3)):
            return None
        dist = float(np.linalg.norm(e.position - new.position))
        if dist > acfg.band_factor * gate or not sizes_compatible(
                e.extent, e.extent_views > 0, new.extent, truncated, acfg):
            return None
        # The cheap tests first: the scene similarity compares every pair of views.
        margin = 0.5 * e.extent + acfg.occlusion_margin
        if occluded(e.position, frame.depth, frame.intrinsics, frame.t_map_optical, margin):
            return None
        sim = max((scene_similarity(e.views, v) for v in new.views), default=0.0)
        if sim < acfg.scene_min:
            return None
        return dist, gate, association_score(sim, dist, gate, self.config.match)

    def _near(self, new: MemoryEntry, touched: set[int]) -> list[MemoryEntry]:
        """Entries that may lie within the band of ``new``, by id (same-frame ones out)."""
        acfg = self.config.association
        reach = new.extent if new.extent_views else max(new.extent, self._max_extent)
        radius = acfg.band_factor * (acfg.gate_min + acfg.gate_factor * reach)
        x = new.position
        return [self._entries[i] for i in sorted(self._grid.near(float(x[0]), float(x[1]),
                                                                 radius))
                if i != new.id and not (self.config.exclude_same_frame and i in touched)]

    def _instance_association(self, new: MemoryEntry, touched: set[int], frame: Frame
                              ) -> DetectionFate:
        """Label-free association (module docstring): the best entry within its gate,
        else feature matching among those within the band, else a new entry."""
        best: tuple[float, int, MemoryEntry] | None = None
        band: list[tuple[float, int, MemoryEntry]] = []
        for e in self._near(new, touched):
            pair = self._pair(e, new, frame)
            if pair is None:
                continue
            dist, gate, score = pair
            if dist <= gate:
                if best is None or score > best[0]:
                    best = (score, e.id, e)
            else:
                band.append((score, e.id, e))
        if best is not None:
            return self._merge(best[2], new, f"within gate, score {best[0]:.3f}",
                               touched, frame)
        if not band:
            return self._insert(new, "no entry within the gate")
        if not self.config.use_feature_matching:
            return self._insert(new, "in the band, matching off")
        band.sort(key=lambda s: (-s[0], s[1]))
        best_count = 0
        for _, _, e in band[: self.config.match.max_feature_candidates]:
            count = self.matcher.count_matches(e.crops, new.crops)
            if count >= self.config.match.tau_m:
                return self._merge(e, new, f"in the band, {count} matches", touched, frame)
            best_count = max(best_count, count)
        return self._insert(new, f"in the band, {best_count} matches")

    def _absorb_neighbours(self, stored: MemoryEntry, touched: set[int], frame: Frame
                           ) -> list[int]:
        """Entries that now lie within ``stored``'s gate (and agree in size, scene and
        occlusion) are the same object seen apart before: merge them into it."""
        absorbed = []
        for e in self._near(stored, touched):
            pair = self._pair(e, stored, frame)
            if pair is not None and pair[0] <= pair[1]:
                merge_entry(stored, e, self.config.entry, self.config.evidence,
                            self.concepts)
                stored.first_seen = min(stored.first_seen, e.first_seen)
                stored.rejections += e.rejections
                self._entries.pop(e.id)
                self._index.remove_entry(e)
                self._grid.remove(e.id)
                self._gone(e.id)
                if self.db:
                    self.db.delete(e.id)
                absorbed.append(e.id)
        for label in stored.labels:
            self._index.add(stored.id, label)
        return absorbed

    def _paper_association(self, new: MemoryEntry, touched: set[int]) -> DetectionFate:
        """The paper's rule: S_m screening among entries with the same top label."""
        mcfg = self.config.match
        ids = [i for i in self._index.ids_by_label.get(new.label, set())
               if self._entries[i].label == new.label]
        candidates = [self._entries[i] for i in sorted(ids)
                      if not (self.config.exclude_same_frame and i in touched)]
        if not candidates:
            return self._insert(new, "new label" if not ids else "only same-frame entries")
        scored = sorted(
            ((similarity_score(e.histogram, new.histogram, e.position, new.position, mcfg), e)
             for e in candidates),
            key=lambda se: (-se[0], se[1].id),
        )
        best_score, best = scored[0]
        decision = screen(best_score, mcfg)
        if decision is Decision.SAME:
            return self._merge(best, new, f"S_m {best_score:.3f} > tau_u")
        if decision is Decision.NEW:
            return self._insert(new, f"S_m {best_score:.3f} < tau_l")
        if not self.config.use_feature_matching:
            return self._insert(new, f"S_m {best_score:.3f} ambiguous, matching off")
        ambiguous = [(s, e) for s, e in scored if screen(s, mcfg) is Decision.AMBIGUOUS]
        best_count = 0
        for s, e in ambiguous[: mcfg.max_feature_candidates]:
            count = self.matcher.count_matches(e.crops, new.crops)
            if count >= mcfg.tau_m:
                return self._merge(e, new, f"S_m {s:.3f} ambiguous, {count} matches")
            best_count = max(best_count, count)
        return self._insert(new, f"S_m {best_score:.3f} ambiguous, {best_count} matches")

    def _insert(self, new: MemoryEntry, reason: str) -> DetectionFate:
        new.id = self._next_id
        self._next_id += 1
        if self.db:
            self.db.insert(new)
        self._add(new)
        return DetectionFate(Fate.INSERTED, new.id, reason)

    def _merge(self, stored: MemoryEntry, new: MemoryEntry, reason: str,
               touched: set[int] | None = None, frame: Frame | None = None) -> DetectionFate:
        before = stored.crops_total
        old_labels = set(stored.labels)
        merge_entry(stored, new, self.config.entry, self.config.evidence, self.concepts)
        for label in stored.labels:
            if label not in old_labels:
                self._index.add(stored.id, label)
        if frame is not None:
            absorbed = self._absorb_neighbours(stored, touched or set(), frame)
            if absorbed:
                reason += f", absorbed {absorbed}"
                before = stored.crops_total - len(stored.crops)
        self._place(stored)
        if self.db:
            self.db.update(stored, stored.crops_total - before)
        return DetectionFate(Fate.MERGED, stored.id, reason)
