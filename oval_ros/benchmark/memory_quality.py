"""Memory quality as the evaluator sees it: entries matched to the simulator's instances.

EVALUATION ONLY: this module reads ground truth (the world's objects and what the camera's
segmentation showed); the robot's nodes never call it.

An entry is matched to the instance nearest to its position X (3-D distance to the
instance's parts, 0 inside one) when that is within ``match_distance``; otherwise it is
a phantom. A *seen* object is one that covered at least ``min_seen_fraction`` of some
frame's pixels (200 px at 320x240). Figures, per memory snapshot:

- ``entries_per_seen_object``: all entries over seen objects (the issue's headline);
- ``entries_per_matched_object``: matched entries over the distinct objects they match
  (1.0 = no duplicates);
- ``label_purity``: share of matched entries whose top label names their instance's
  category (head-of-label match of the category or a lexicon synonym);
- ``recall``: share of seen objects with at least one matched entry;
- ``phantoms``: entries matched to no instance.

Goal queries are judged by :func:`wrong_candidates`: returned entries whose instance is not
of the goal category (phantoms included).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from oval_ros.goals.labels import normalise_label
from oval_ros.goals.synonyms import SynonymProvider
from oval_ros.memory.kmp import names_head
from sim_bridge.world import ObjectInstance, Part


@dataclass(frozen=True)
class QualityConfig:
    """Matching radius (m) and the seen-object threshold (fraction of a frame's pixels)."""

    match_distance: float = 0.3
    min_seen_fraction: float = 200.0 / (320 * 240)


@dataclass(frozen=True)
class EntryView:
    """What the evaluator needs of one entry: id, top label, position X (map, m)."""

    id: int
    label: str
    position: tuple[float, float, float]


@dataclass(frozen=True)
class MemoryQuality:
    """One snapshot's figures (see the module docstring); ratios are NaN when undefined."""

    entries: int
    seen_objects: int
    matched_objects: int
    entries_per_seen_object: float
    entries_per_matched_object: float
    label_purity: float
    recall: float
    phantoms: int

    def to_dict(self) -> dict[str, float | int]:
        """JSON-ready figures."""
        return asdict(self)


def part_distance(part: Part, x: float, y: float, z: float) -> float:
    """3-D distance from a point to one primitive part (0 inside)."""
    dx, dy = x - part.center[0], y - part.center[1]
    if part.shape == "cylinder":
        h = max(math.hypot(dx, dy) - part.half_extents[0], 0.0)
    else:
        c, s = math.cos(part.yaw), math.sin(part.yaw)
        qx = max(abs(c * dx + s * dy) - part.half_extents[0], 0.0)
        qy = max(abs(-s * dx + c * dy) - part.half_extents[1], 0.0)
        h = math.hypot(qx, qy)
    v = max(abs(z - part.center[2]) - part.half_extents[2], 0.0)
    return math.hypot(h, v)


def object_distance_3d(obj: ObjectInstance, point: Sequence[float]) -> float:
    """3-D distance from a point to the nearest part of an instance."""
    x, y, z = (float(c) for c in point[:3])
    return min(part_distance(p, x, y, z) for p in obj.parts)


def match_entries(entries: Iterable[EntryView], objects: Sequence[ObjectInstance],
                  config: QualityConfig | None = None) -> dict[int, int | None]:
    """entry id -> instance id of the nearest instance within ``match_distance`` (None)."""
    cfg = config or QualityConfig()
    out: dict[int, int | None] = {}
    for e in entries:
        best: tuple[float, int] | None = None
        for o in objects:
            d = object_distance_3d(o, e.position)
            if d <= cfg.match_distance and (best is None or (d, o.instance_id) < best):
                best = (d, o.instance_id)
        out[e.id] = None if best is None else best[1]
    return out


@lru_cache(maxsize=1)
def _lexicon() -> SynonymProvider:
    return SynonymProvider()


@lru_cache(maxsize=256)
def category_terms(category: str) -> tuple[str, ...]:
    """The category and its lexicon synonyms, normalised (what counts as naming it)."""
    expansion = _lexicon().expand(category)
    terms = [normalise_label(category), *(normalise_label(s) for s in expansion.synonyms)]
    return tuple(dict.fromkeys(t for t in terms if t))


def names_category(label: str, category: str) -> bool:
    """Whether a label names the category: a category term is its head."""
    text = normalise_label(label)
    return bool(text) and any(names_head(text, t) for t in category_terms(category))


def seen_pixels(counts: NDArray[np.int64], seg: NDArray[np.int32]) -> NDArray[np.int64]:
    """``counts`` (max pixels per instance id so far, index = id) updated by one frame."""
    frame = np.bincount(np.where(seg > 0, seg, 0).ravel())
    frame[0] = 0
    if frame.size > counts.size:
        counts = np.concatenate([counts, np.zeros(frame.size - counts.size, np.int64)])
    counts[: frame.size] = np.maximum(counts[: frame.size], frame)
    return counts


def memory_quality(entries: Sequence[EntryView], objects: Sequence[ObjectInstance],
                   max_pixels: Mapping[int, int], frame_pixels: int,
                   config: QualityConfig | None = None) -> MemoryQuality:
    """The snapshot's figures; ``max_pixels``: instance id -> most pixels in one frame,
    ``frame_pixels``: pixels per frame (width x height)."""
    cfg = config or QualityConfig()
    by_id = {o.instance_id: o for o in objects}
    need = cfg.min_seen_fraction * frame_pixels
    seen = {i for i, n in max_pixels.items() if n >= need and i in by_id}
    matched = match_entries(entries, objects, cfg)
    hits = [(e, matched[e.id]) for e in entries if matched[e.id] is not None]
    objects_hit = {i for _, i in hits}
    pure = sum(1 for e, i in hits if i is not None and names_category(e.label,
                                                                        by_id[i].category))

    def ratio(a: float, b: float) -> float:
        return a / b if b else float("nan")

    return MemoryQuality(
        entries=len(entries), seen_objects=len(seen), matched_objects=len(objects_hit),
        entries_per_seen_object=ratio(len(entries), len(seen)),
        entries_per_matched_object=ratio(len(hits), len(objects_hit)),
        label_purity=ratio(pure, len(hits)),
        recall=ratio(len(seen & objects_hit), len(seen)),
        phantoms=len(entries) - len(hits),
    )


def wrong_candidates(candidates: Sequence[EntryView], goal_category: str,
                     objects: Sequence[ObjectInstance], config: QualityConfig | None = None
                     ) -> int:
    """How many of a goal query's entries are not an instance of the goal's category."""
    matched = match_entries(candidates, objects, config)
    category = {o.instance_id: o.category for o in objects}
    return sum(1 for e in candidates if category.get(matched[e.id] or -1) != goal_category)
