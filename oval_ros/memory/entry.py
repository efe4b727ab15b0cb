"""One memory entry {S, I, X, H, C} and the paper's merge rule (paper §III-C.2–3)."""

from __future__ import annotations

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


@dataclass
class MemoryEntry:
    """A remembered object instance.

    ``label`` S (normalised), ``crops`` I (≤ N RGB crops, oldest first), ``position`` X
    (map frame, m), ``histogram`` H (HSV, sum 1), ``confidence`` C. ``crops_total``
    counts every crop ever added, so crop k of the buffer has sequence number
    ``crops_total − len(crops) + k`` (the store persists crops by that number).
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


def merge_entry(stored: MemoryEntry, new: MemoryEntry, config: EntryConfig) -> bool:
    """Merge observation j (``new``) into the matched entry i (``stored``).

    If C_i ≤ C_j: X_i, H_i, C_i ← X_j, H_j, C_j and I_i is refined by I_j (j's crops
    appended, oldest dropped past N). If C_i > C_j the paper keeps i's descriptors; the
    crops follow ``config.add_crops_when_weaker``. Either way the observation count and
    last-seen stamp advance. Returns whether i's descriptors were overwritten.
    """
    overwrite = stored.confidence <= new.confidence
    if overwrite:
        stored.position = new.position
        stored.histogram = new.histogram
        stored.confidence = new.confidence
    if overwrite or config.add_crops_when_weaker:
        add_crops(stored, new.crops, config.buffer_size)
    stored.observations += new.observations
    stored.last_seen = max(stored.last_seen, new.last_seen)
    return overwrite
