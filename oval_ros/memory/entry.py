"""One memory entry {S, I, X, H, C} and the paper's merge rule (paper §III-C.2–3)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import cv2
import numpy as np
from numpy.typing import NDArray

from oval_ros.geometry import FloatArray
from oval_ros.memory.descriptors import Box

Crop = NDArray[np.uint8]


@dataclass(frozen=True)
class EntryConfig:
    """Image-buffer settings; the paper names the buffer limit N but prints no value.

    ``add_crops_when_weaker``: the paper refines I_i by I_j only in its C_i ≤ C_j clause
    and says nothing of C_i > C_j; False keeps that literal reading (the buffer keeps the
    views of the most confident observations), True adds the weaker views too.
    """

    buffer_size: int = 5
    crop_max_side: int = 128
    add_crops_when_weaker: bool = False


@dataclass(frozen=True)
class EvidenceConfig:
    """How observations become label evidence and scene views of an entry.

    An observation j adds ``w_j = score_j · max(C_j, min_weight)`` to the weight of its
    label: a near, central, confident view says more about what an object is than a far,
    marginal one, and ``min_weight`` keeps far views from counting for nothing.
    ``rejection_factor`` multiplies the weight of every label naming a goal that failed
    verification at this entry (0: that evidence is dropped; later views may add it back).
    ``max_views``: scene histograms kept per entry (the views it was seen in); a new one is
    kept when it is less similar than ``novel_view`` to every kept one (oldest dropped).
    """

    min_weight: float = 0.05
    rejection_factor: float = 0.0
    max_views: int = 8
    novel_view: float = 0.8


@dataclass(slots=True)
class MemoryEntry:
    """A remembered object instance: one physical object, its labels as evidence.

    ``labels``: normalised label → evidence weight (insertion order = first seen);
    ``label`` S is the top label (highest weight, earliest on ties; "" when every label's
    evidence was rejected). ``crops`` I (≤ N RGB crops, oldest first), ``position`` X
    (map frame, m), ``histogram`` H (HSV, sum 1; the most confident view's, as the paper
    keeps it), ``confidence`` C. ``extent`` (m): the object's size, mean over untruncated
    views (``extent_views`` of them; 0 views: the largest truncated lower bound).
    ``position_weight``: the summed weight of the views X averages. ``views``: the scene
    histograms of distinct views. ``rejections``: goals that failed verification here.
    ``crops_total`` counts every crop ever added, so crop k of the buffer has sequence
    number ``crops_total − len(crops) + k`` (the store persists crops by that number).
    """

    id: int
    label: str
    position: FloatArray
    histogram: NDArray[np.float32]
    confidence: float
    crops: list[Crop] = field(default_factory=list)
    first_seen: float = 0.0
    last_seen: float = 0.0
    observations: int = 1
    scene_key: str = ""
    raw_label: str = ""
    crops_total: int = 0
    labels: dict[str, float] = field(default_factory=dict)
    extent: float = 0.0
    extent_views: int = 0
    position_weight: float = 0.0
    views: list[NDArray[np.float32]] = field(default_factory=list)
    rejections: int = 0


def _heaviest(weights: dict[str, float]) -> str:
    """The key with the most weight (the first seen among equals); "" for none."""
    best, best_w = "", 0.0
    for key, weight in weights.items():
        if weight > best_w:
            best, best_w = key, weight
    return best


def top_label(labels: dict[str, float], concept: Callable[[str], str] | None = None) -> str:
    """S_i: the label with the most evidence; with ``concept`` (label -> the concept it
    names, see :mod:`oval_ros.goals.concepts`) the heaviest label of the concept with the
    most summed evidence, so "sofa" + "brown sofa" + "couch" outweigh one "coffee table"."""
    if concept is None:
        return _heaviest(labels)
    totals: dict[str, float] = {}
    for label, weight in labels.items():
        key = concept(label)
        totals[key] = totals.get(key, 0.0) + weight
    best = _heaviest(totals)
    return _heaviest({k: w for k, w in labels.items() if concept(k) == best})


def observation_weight(score: float, confidence: float, config: EvidenceConfig) -> float:
    """w_j = score_j · max(C_j, min_weight): the evidence one observation adds."""
    return score * max(confidence, config.min_weight)


def make_crop(rgb: NDArray[np.uint8], box: Box, max_side: int) -> Crop:
    """The box's pixels, downscaled (area interpolation) so the longer side ≤ max_side."""
    crop = rgb[box[1]: box[3], box[0]: box[2]]
    longest = max(crop.shape[0], crop.shape[1])
    if longest <= max_side:
        return np.ascontiguousarray(crop)
    scale = max_side / longest
    size = (max(1, round(crop.shape[1] * scale)), max(1, round(crop.shape[0] * scale)))
    return np.asarray(cv2.resize(crop, size, interpolation=cv2.INTER_AREA), np.uint8)


def add_crops(entry: MemoryEntry, crops: list[Crop], buffer_size: int) -> None:
    """Append crops to I, dropping the oldest past N = ``buffer_size``."""
    entry.crops.extend(crops)
    entry.crops_total += len(crops)
    del entry.crops[: max(0, len(entry.crops) - buffer_size)]


def add_view(entry: MemoryEntry, histogram: NDArray[np.float32], config: EvidenceConfig
             ) -> None:
    """Keep ``histogram`` among the entry's views unless a kept view is as similar."""
    if any(float(np.minimum(v, histogram).sum()) >= config.novel_view for v in entry.views):
        return
    entry.views.append(histogram)
    del entry.views[: max(0, len(entry.views) - config.max_views)]


def merge_entry(stored: MemoryEntry, new: MemoryEntry, config: EntryConfig,
                evidence: EvidenceConfig | None = None,
                concept: Callable[[str], str] | None = None) -> bool:
    """Merge observation j (``new``) into the matched entry i (``stored``).

    The paper's rule for H, C and I: if C_i ≤ C_j, H_i, C_i ← H_j, C_j and I_i is refined
    by I_j (j's crops appended, oldest dropped past N); if C_i > C_j i's stay and the crops
    follow ``config.add_crops_when_weaker``. Ours: X becomes the evidence-weighted mean of
    the views' positions (one view's X jumps by decimetres around a large object), j's label
    evidence is added to i's distribution and S_i is its top label (by ``concept``), the
    extent is averaged over untruncated views, and j's scene view is kept when it is a novel
    one. The observation count and last-seen stamp advance. Returns whether H_i, C_i were replaced.
    """
    overwrite = stored.confidence <= new.confidence
    if overwrite:
        stored.histogram = new.histogram
        stored.confidence = new.confidence
    if overwrite or config.add_crops_when_weaker:
        add_crops(stored, new.crops, config.buffer_size)
    total = stored.position_weight + new.position_weight
    if total > 0.0:
        stored.position = (stored.position * stored.position_weight
                           + new.position * new.position_weight) / total
    stored.position_weight = total
    for label, weight in new.labels.items():
        stored.labels[label] = stored.labels.get(label, 0.0) + weight
    stored.label = top_label(stored.labels, concept)
    merge_extent(stored, new)
    for view in new.views:
        add_view(stored, view, evidence or EvidenceConfig())
    stored.observations += new.observations
    stored.last_seen = max(stored.last_seen, new.last_seen)
    return overwrite


def merge_extent(stored: MemoryEntry, new: MemoryEntry) -> None:
    """Mean extent over untruncated views; truncated ones only raise a lower bound."""
    if new.extent_views > 0:
        n = stored.extent_views
        stored.extent = (stored.extent * n + new.extent * new.extent_views) / (
            n + new.extent_views) if n else new.extent
        stored.extent_views = n + new.extent_views
    elif stored.extent_views == 0:
        stored.extent = max(stored.extent, new.extent)


def reject_terms(entry: MemoryEntry, names: list[str], config: EvidenceConfig,
                 concept: Callable[[str], str] | None = None) -> list[str]:
    """"This entry is not a <goal>": multiply the weight of each label in ``names`` (the
    labels naming the goal) by ``rejection_factor``; labels left with no weight go. Returns
    the labels that went."""
    gone = []
    for label in names:
        if label not in entry.labels:
            continue
        weight = entry.labels[label] * config.rejection_factor
        if weight > 0.0:
            entry.labels[label] = weight
        else:
            del entry.labels[label]
            gone.append(label)
    entry.label = top_label(entry.labels, concept)
    entry.rejections += 1
    return gone
