"""The open-semantic memory: detections in, entries inserted or merged, queries out.

Pipeline per detection (paper §III-C): validation → label pre-processing (keyword
filter) → descriptors X, H, C and crop → S_m screening against stored entries of the same
normalised label → feature matching in the ambiguous band → insert or merge; each change
is committed to SQLite when the store has a database.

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
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from oval_ros.detections import Detection
from oval_ros.geometry import CameraIntrinsics, FloatArray
from oval_ros.memory.descriptors import (
    Box,
    DescriptorConfig,
    confidence,
    depth_at_box_centre,
    hsv_histogram,
    object_position,
)
from oval_ros.memory.entry import EntryConfig, MemoryEntry, make_crop, merge_entry
from oval_ros.memory.features import FeatureConfig, FeatureMatcher, OpenCVMatcher
from oval_ros.memory.matching import Decision, MatchConfig, screen, similarity_score
from oval_ros.memory.persistence import MemoryDB
from oval_ros.memory.preprocess import LabelConfig, LabelPreprocessor
from oval_ros.memory.query import LabelIndex, QueryResult, query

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
    entry: EntryConfig = field(default_factory=EntryConfig)
    features: FeatureConfig = field(default_factory=FeatureConfig)
    use_feature_matching: bool = True
    exclude_same_frame: bool = True
    synchronous: str = "FULL"


class Action(Enum):
    """What became of one detection."""

    INSERTED = "inserted"
    MERGED = "merged"
    DROPPED = "dropped"


@dataclass(frozen=True)
class Outcome:
    """One detection's fate: the entry it created or merged into (None if dropped)."""

    action: Action
    entry_id: int | None
    reason: str


def clip_box(box: Box, width: int, height: int) -> Box:
    """The box intersected with the image [0, width) × [0, height)."""
    return (min(max(box[0], 0), width), min(max(box[1], 0), height),
            min(max(box[2], 0), width), min(max(box[3], 0), height))


class MemoryStore:
    """The memory model C = {S_i, I_i, X_i, H_i, C_i} of one scene/floor key."""

    def __init__(
        self,
        config: MemoryConfig | None = None,
        db_path: str | Path | None = None,
        scene_key: str = "default",
        matcher: FeatureMatcher | None = None,
    ) -> None:
        self.config = config or MemoryConfig()
        self.preprocessor = LabelPreprocessor(self.config.labels)
        self.matcher: FeatureMatcher = matcher or OpenCVMatcher(self.config.features)
        self.db = MemoryDB(db_path, self.config.synchronous) if db_path is not None else None
        self.dropped: Counter[str] = Counter()
        self._entries: dict[int, MemoryEntry] = {}
        self._index = LabelIndex()
        self._next_id = self.db.next_id() if self.db else 1
        self.scene_key = scene_key
        self.load_scene(scene_key)

    # --- scene management -------------------------------------------------------------
    def load_scene(self, scene_key: str) -> int:
        """Make ``scene_key`` current, with its entries from the database; returns count."""
        self.scene_key = scene_key
        self._entries.clear()
        self._index = LabelIndex()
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
            self._entries.clear()
            self._index = LabelIndex()
        return count

    def close(self) -> None:
        """Close the database."""
        if self.db:
            self.db.close()

    # --- entries ------------------------------------------------------------------------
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
        """Remove an entry (verification failed, or a user asked); False if unknown."""
        entry = self._entries.pop(entry_id, None)
        if entry is None:
            return False
        self._index.remove(entry_id, entry.label)
        if self.db:
            self.db.delete(entry_id)
        return True

    def query(
        self, goal: str, synonyms: Iterable[str] = (), position: Sequence[float] | None = None
    ) -> QueryResult:
        """Entries whose label has the goal or a synonym as its head, best first."""
        return query(goal, synonyms, self._index, self._entries, self.preprocessor, position)

    def _add(self, entry: MemoryEntry) -> None:
        self._entries[entry.id] = entry
        self._index.add(entry.id, entry.label)

    # --- insertion ------------------------------------------------------------------------
    def insert_detections(
        self,
        rgb: NDArray[np.uint8],
        depth: NDArray[np.floating],
        intrinsics: CameraIntrinsics,
        t_map_optical: FloatArray,
        detections: Sequence[Detection],
        stamp: float,
    ) -> list[Outcome]:
        """Insert or merge each detection of one frame; one outcome per detection."""
        height, width = depth.shape
        if rgb.shape[:2] != (height, width) or (intrinsics.width, intrinsics.height) != (
            width, height
        ):
            raise ValueError("colour, depth and intrinsics sizes differ")
        scene_hist: NDArray[np.float32] | None = None
        touched: set[int] = set()
        outcomes = []
        for det in detections:
            new = self._observation(rgb, depth, intrinsics, t_map_optical, det, stamp)
            if isinstance(new, str):
                self.dropped[new] += 1
                outcomes.append(Outcome(Action.DROPPED, None, new))
                continue
            if scene_hist is None:
                scene_hist = hsv_histogram(rgb, self.config.descriptors.hist_bins)
            new.histogram = scene_hist
            outcome = self._insert_or_merge(new, touched)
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
        position = object_position(
            depth, box, intrinsics, t_map_optical, cfg.depth_window, cfg.inner_fraction
        )
        if d is None or position is None:
            return REASON_NO_DEPTH
        crop = make_crop(rgb, box, self.config.entry.crop_max_side)
        sigma = cfg.sigma * intrinsics.width / cfg.sigma_reference_width
        return MemoryEntry(
            id=-1, label=check.label, position=position,
            histogram=np.zeros(0, np.float32),
            confidence=confidence(box, d, (intrinsics.width, intrinsics.height), sigma),
            crops=[crop], first_seen=stamp, last_seen=stamp, observations=1,
            scene_key=self.scene_key, raw_label=det.label, crops_total=1,
        )

    def _insert_or_merge(self, new: MemoryEntry, touched: set[int]) -> Outcome:
        mcfg = self.config.match
        ids = self._index.ids_by_label.get(new.label, set())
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

    def _insert(self, new: MemoryEntry, reason: str) -> Outcome:
        new.id = self._next_id
        self._next_id += 1
        if self.db:
            self.db.insert(new)
        self._add(new)
        return Outcome(Action.INSERTED, new.id, reason)

    def _merge(self, stored: MemoryEntry, new: MemoryEntry, reason: str) -> Outcome:
        before = stored.crops_total
        merge_entry(stored, new, self.config.entry)
        if self.db:
            self.db.update(stored, stored.crops_total - before)
        return Outcome(Action.MERGED, stored.id, reason)
