"""Simulated open-vocabulary auto-labeller: segmentation image -> noisy labelled boxes (no ROS).

It imitates what the auto-label mode of Grounded-SAM2 or Florence-2 prints for a frame
(the paper, Sec. III-C, feeds such labels to the memory): one box per visible instance with
a varied wording ("couch", "grey sofa", "sectional couch"), colour adjectives, junk labels
for walls / floor / ceiling / the whole scene, misses that grow with distance, small size and
closeness to the image margin, occasional wrong labels from a confusion table, and a score.
The noise model is ours (the paper has none); every rate is a :class:`LabellerConfig` field.

The output is only ``Detection(label, score, box)``: the ground-truth category never leaves
this module except through :func:`evaluation_category_of`, which is for evaluation only.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import yaml
from numpy.typing import NDArray
from scipy import ndimage

from oval_ros.detections import Detection
from sim_bridge.world import SEG_FLOOR, SEG_WALL, ObjectInstance

DEFAULT_VOCABULARY_PATH = Path(__file__).with_name("data") / "vocabulary.yaml"
JUNK_KINDS = ("wall", "floor", "ceiling", "scene")


@dataclass(frozen=True)
class InstanceInfo:
    """What the labeller may know about one segmentation instance (built from the World)."""

    category: str
    color_name: str


def instance_infos(objects: Iterable[ObjectInstance]) -> dict[int, InstanceInfo]:
    """The labeller's view of World objects: instance id -> (category, colour name)."""
    return {o.instance_id: InstanceInfo(o.category, o.color_name) for o in objects}


@dataclass(frozen=True)
class Vocabulary:
    """Wordings per category, confusion targets per category and junk labels per region kind."""

    wordings: Mapping[str, tuple[str, ...]]
    confusions: Mapping[str, tuple[str, ...]]
    junk: Mapping[str, tuple[str, ...]]

    @property
    def categories(self) -> tuple[str, ...]:
        """The categories in file order."""
        return tuple(self.wordings)


def _validate(vocab: Vocabulary) -> None:
    seen: dict[str, str] = {}
    for cat, words in vocab.wordings.items():
        if len(words) < 3 or not any(" " in w for w in words):
            raise ValueError(f"category {cat!r} needs >= 3 wordings incl. a multi-word one")
        for w in words:
            if w in seen:
                raise ValueError(f"wording {w!r} is used by {seen[w]!r} and {cat!r}")
            seen[w] = cat
        targets = vocab.confusions.get(cat, ())
        if not targets or any(t not in vocab.wordings or t == cat for t in targets):
            raise ValueError(f"category {cat!r} needs confusion targets among other categories")
    missing = [k for k in JUNK_KINDS if not vocab.junk.get(k)]
    if missing:
        raise ValueError(f"vocabulary lacks junk labels for {missing}")


def load_vocabulary(path: str | Path | None = None) -> Vocabulary:
    """Read a vocabulary YAML (format in data/vocabulary.yaml); None = the packaged one."""
    raw = yaml.safe_load(Path(path or DEFAULT_VOCABULARY_PATH).read_text(encoding="utf-8"))
    vocab = Vocabulary(
        wordings={str(c): tuple(str(w) for w in ws) for c, ws in raw["categories"].items()},
        confusions={str(c): tuple(str(t) for t in ts) for c, ts in raw["confusions"].items()},
        junk={str(k): tuple(str(w) for w in ws) for k, ws in raw["junk"].items()},
    )
    _validate(vocab)
    return vocab


@lru_cache(maxsize=1)
def _default_vocabulary() -> Vocabulary:
    return load_vocabulary()


def evaluation_category_of(label: str, vocabulary: Vocabulary | None = None) -> str | None:
    """The category whose wording ``label`` is, after dropping leading adjectives.

    FOR EVALUATION AND FAILURE ANALYSIS ONLY: robot code (mapping, memory, navigation) must
    never call this, because a real labeller offers no such oracle. Junk and unknown labels
    give None; a wrong label gives the category it names, not the object's true category.
    """
    vocab = vocabulary or _default_vocabulary()
    index = {w: c for c, ws in vocab.wordings.items() for w in ws}
    words = label.strip().lower().split()
    for start in range(len(words)):
        category = index.get(" ".join(words[start:]))
        if category is not None:
            return category
    return None


@dataclass(frozen=True)
class LabellerConfig:
    """Noise model of :class:`AutoLabeller`; defaults are ours, chosen to look like real output.

    Error rates (``miss_*``, ``wrong_label_rate``, ``junk_rate``, ``scene_junk_rate``,
    ``score_noise_std``) are multiplied by ``noise_scale``: 0 is a perfect labeller (every
    visible instance once, right category, no junk), 1 the defaults. Wording variety
    (``canonical_rate``, ``adjective_rate``) is not an error and is not scaled.

    Miss probability of an instance with median depth d, box area fraction a (box px² over
    image px²) and gap g px between box and the nearest image border:
    ``1 - (1 - s·p_0)(1 - s·p_d)(1 - s·p_a)(1 - s·p_g)`` with s = noise_scale,
    ``p_0 = miss_base``, ``p_d = miss_per_metre·max(0, d - miss_distance_start)``,
    ``p_a = miss_small·max(0, 1 - a / small_area_fraction)``,
    ``p_g = miss_margin·max(0, 1 - g / (margin_fraction·min(W, H)))``; each p and each s·p
    is clipped to [0, 1]. Depth +inf (beyond range) gives p_d = 1, -inf counts as 0 m.
    """

    noise_scale: float = 1.0
    min_pixels: int = 40  # instances / regions with fewer mask pixels are never labelled
    miss_base: float = 0.03
    miss_distance_start: float = 2.0  # m; no distance misses nearer than this
    miss_per_metre: float = 0.08  # per metre beyond miss_distance_start
    small_area_fraction: float = 0.004  # box area fraction below which misses grow
    miss_small: float = 0.5  # extra miss probability as the box area goes to 0
    margin_fraction: float = 0.05  # margin width as a fraction of min(width, height)
    miss_margin: float = 0.3  # extra miss probability for a box touching the border
    wrong_label_rate: float = 0.05  # a wording of a confusion target instead
    junk_rate: float = 0.3  # per wall / floor / ceiling region and frame
    scene_junk_rate: float = 0.1  # per frame: "various objects", "room", ... (whole image)
    canonical_rate: float = 0.5  # first wording of the category; else one of the others
    adjective_rate: float = 0.3  # prefix the object's colour name
    score_min: float = 0.3  # score of a tiny, far, cornered correct detection
    score_max: float = 0.95  # score of a big, near, central correct detection
    score_size_fraction: float = 0.05  # box area fraction where the size term saturates
    score_distance_scale: float = 3.0  # m; distance term = 1 / (1 + d / scale)
    wrong_label_score_factor: float = 0.75  # wrong labels score lower
    score_noise_std: float = 0.05
    junk_score_min: float = 0.3
    junk_score_max: float = 0.6


def _wire(score: float) -> float:
    """The score as float32 holds it: Detections carry float32, so in-process and ROS
    consumers see the same value."""
    return float(np.float32(score))


def _clip01(p: float) -> float:
    return min(1.0, max(0.0, p))


class AutoLabeller:
    """Seeded noisy labeller: ``label(seg, depth, instances)`` -> list of Detection."""

    def __init__(self, vocabulary: Vocabulary, config: LabellerConfig, seed: int) -> None:
        self.vocabulary = vocabulary
        self.config = config
        self._seed = seed
        self._rng = np.random.default_rng(seed)

    def miss_probability(
        self, distance: float, box: tuple[int, int, int, int], width: int, height: int
    ) -> float:
        """Probability that an instance is not reported (formula in LabellerConfig)."""
        c, s = self.config, self.config.noise_scale
        area = (box[2] - box[0]) * (box[3] - box[1]) / float(width * height)
        gap = min(box[0], box[1], width - box[2], height - box[3])
        margin = c.margin_fraction * min(width, height)
        terms = (
            c.miss_base,
            c.miss_per_metre * max(0.0, distance - c.miss_distance_start),
            c.miss_small * max(0.0, 1.0 - area / c.small_area_fraction),
            c.miss_margin * max(0.0, 1.0 - gap / margin) if margin > 0 else 0.0,
        )
        keep = 1.0
        for t in terms:
            keep *= 1.0 - _clip01(s * _clip01(t))
        return 1.0 - keep

    def base_score(
        self, distance: float, box: tuple[int, int, int, int], width: int, height: int
    ) -> float:
        """Noise-free score of a correct label: mean of size, nearness and centrality terms."""
        c = self.config
        area = (box[2] - box[0]) * (box[3] - box[1]) / float(width * height)
        size = min(1.0, math.sqrt(area / c.score_size_fraction))
        near = 1.0 / (1.0 + max(0.0, distance) / c.score_distance_scale)
        du = (box[0] + box[2]) / 2.0 - width / 2.0
        dv = (box[1] + box[3]) / 2.0 - height / 2.0
        centre = 1.0 - min(1.0, math.hypot(du, dv) / math.hypot(width / 2.0, height / 2.0))
        q = (size + near + centre) / 3.0
        return c.score_min + (c.score_max - c.score_min) * q

    def label(
        self,
        seg: NDArray[np.int32],
        depth: NDArray[np.float32],
        instances: Mapping[int, InstanceInfo],
        frame_key: int | None = None,
    ) -> list[Detection]:
        """Detections for one frame, sorted by descending score.

        ``seg`` holds instance ids (>= 1) or SEG_* values; ids missing from ``instances``
        are ignored. ``depth`` is metres (+inf beyond range, -inf too near). With a
        ``frame_key`` (e.g. the frame's stamp in ns) the noise comes from a stream seeded by
        (seed, frame_key), so a frame gets the same labels whatever frames came before it —
        in-process and over ROS, where a frame may be dropped; without one, from one stream.
        """
        rng = self._rng if frame_key is None else np.random.default_rng([self._seed, frame_key])
        out = self._objects(seg, depth, instances, rng) + self._junk(seg, rng)
        return sorted(out, key=lambda d: -d.score)

    def _objects(
        self,
        seg: NDArray[np.int32],
        depth: NDArray[np.float32],
        instances: Mapping[int, InstanceInfo],
        rng: np.random.Generator,
    ) -> list[Detection]:
        c = self.config
        height, width = seg.shape
        positive = np.where(seg > 0, seg, 0)
        counts = np.bincount(positive.ravel())
        slices = ndimage.find_objects(positive)
        out: list[Detection] = []
        for iid in sorted(instances):
            if iid < 1 or iid >= len(counts) or counts[iid] < max(1, c.min_pixels):
                continue
            if instances[iid].category not in self.vocabulary.wordings:
                raise ValueError(f"category {instances[iid].category!r} is not in the vocabulary")
            rows, cols = slices[iid - 1]
            box = (int(cols.start), int(rows.start), int(cols.stop), int(rows.stop))
            local = depth[rows, cols][seg[rows, cols] == iid]
            distance = float(np.median(np.where(local == -np.inf, 0.0, local)))
            # Draw every variate for every instance so a rate change moves only its own event.
            u_miss, u_wrong, u_target, u_canon, u_word, u_adj = rng.random(6)
            jitter = float(rng.normal(0.0, 1.0))
            if u_miss < self.miss_probability(distance, box, width, height):
                continue
            info = instances[iid]
            category = info.category
            score = self.base_score(distance, box, width, height)
            if u_wrong < _clip01(c.noise_scale * c.wrong_label_rate):
                targets = self.vocabulary.confusions[category]
                category = targets[int(u_target * len(targets))]
                score *= c.wrong_label_score_factor
            words = self.vocabulary.wordings[category]
            if u_canon < c.canonical_rate:
                text = words[0]
            else:
                text = words[1 + int(u_word * (len(words) - 1))]
            if info.color_name and u_adj < c.adjective_rate:
                text = f"{info.color_name} {text}"
            score = _clip01(score + c.noise_scale * c.score_noise_std * jitter)
            out.append(Detection(text, _wire(score), box))
        return out

    def _junk(self, seg: NDArray[np.int32], rng: np.random.Generator) -> list[Detection]:
        c = self.config
        height, width = seg.shape
        regions: list[tuple[str, tuple[int, int, int, int]]] = []
        for value in (SEG_WALL, SEG_FLOOR):
            comps, n = ndimage.label(seg == value)
            sizes = np.bincount(comps.ravel(), minlength=n + 1)
            for k, (rows, cols) in enumerate(ndimage.find_objects(comps), start=1):
                if sizes[k] < max(1, c.min_pixels):
                    continue
                kind = "wall"
                if value == SEG_FLOOR:
                    mean_row = float(np.nonzero(comps[rows, cols] == k)[0].mean()) + rows.start
                    kind = "ceiling" if mean_row < height / 2.0 else "floor"
                box = (int(cols.start), int(rows.start), int(cols.stop), int(rows.stop))
                regions.append((kind, box))
        regions.append(("scene", (0, 0, width, height)))
        out: list[Detection] = []
        for kind, box in regions:
            rate = c.scene_junk_rate if kind == "scene" else c.junk_rate
            u, u_word, u_score = rng.random(3)
            if u < _clip01(c.noise_scale * rate):
                words = self.vocabulary.junk[kind]
                text = words[int(u_word * len(words))]
                score = c.junk_score_min + (c.junk_score_max - c.junk_score_min) * u_score
                out.append(Detection(text, _wire(float(score)), box))
        return out
