"""Local-feature matching of image buffers, the ambiguous band of instance matching.

The paper counts SuperGlue matches |M_sg| between the buffers F(I_i) and F(I_j) and calls
the instance the same iff |M_sg| ≥ τ_M. Any matcher with ``count_matches`` plugs in (a
learned one included); the embedded default is OpenCV SIFT with Lowe's ratio test, ORB is
the faster alternative. The count of two buffers is the best count over all crop pairs:
a pair of views is what one match set is computed on, and a sum over pairs would grow
with the buffer size N.

τ_M: the paper's 60 is for SuperGlue on full-resolution views. Crops are stored with a
max side of 128 px (``EntryConfig.crop_max_side``). Measured on 128 px crops of a blurred random
pattern: SIFT finds its 500-keypoint cap, the same pattern rotated 20° and scaled 0.8 gives
237 ratio-test matches, an unrelated pattern 1 (ORB: 128 and 9). An object with little
texture (flat-shaded simulator primitives) gives far fewer keypoints, so 60 would make
the band almost always "new"; the default ``MatchConfig.tau_m`` is 20.

Descriptors are cached per crop array (by identity, released with the array), since a
stored entry's buffer is compared again at every re-observation.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import cv2
import numpy as np
from cv2.typing import MatLike
from numpy.typing import NDArray

Crop = NDArray[np.uint8]


class FeatureMatcher(Protocol):
    """Counts local-feature correspondences between two image buffers."""

    def count_matches(self, crops_a: Sequence[Crop], crops_b: Sequence[Crop]) -> int:
        """|M|: the number of accepted matches between the two buffers."""
        ...


@dataclass(frozen=True)
class FeatureConfig:
    """Local-feature matcher settings: ``method`` 'sift' or 'orb', Lowe's ``ratio``."""

    method: str = "sift"
    ratio: float = 0.75
    max_features: int = 500


class OpenCVMatcher:
    """SIFT (L2) or ORB (Hamming) keypoints, brute-force 2-NN and Lowe's ratio test."""

    def __init__(self, config: FeatureConfig = FeatureConfig()) -> None:
        self.config = config
        self._detector: cv2.Feature2D
        if config.method == "sift":
            self._detector = cv2.SIFT.create(nfeatures=config.max_features)
            self._norm = cv2.NORM_L2
        elif config.method == "orb":
            # A small edge threshold and patch so keypoints exist on 128 px crops.
            self._detector = cv2.ORB.create(
                nfeatures=config.max_features, edgeThreshold=15, patchSize=15
            )
            self._norm = cv2.NORM_HAMMING
        else:
            raise ValueError(f"unknown feature method {config.method!r} (sift or orb)")
        self._bf = cv2.BFMatcher(self._norm)
        self._cache: dict[int, MatLike | None] = {}

    def descriptors(self, crop: Crop) -> MatLike | None:
        """Keypoint descriptors of one RGB (or grey) crop; None when it has fewer than 2."""
        grey = cv2.cvtColor(crop, cv2.COLOR_RGB2GRAY) if crop.ndim == 3 else crop
        _, desc = self._detector.detectAndCompute(grey, None)
        if desc is None or len(desc) < 2:
            return None
        return desc

    def cached_descriptors(self, crop: Crop) -> MatLike | None:
        """:meth:`descriptors`, memoised for as long as the crop array lives."""
        key = id(crop)
        if key not in self._cache:
            self._cache[key] = self.descriptors(crop)
            weakref.finalize(crop, self._cache.pop, key, None)
        return self._cache[key]

    def count_pair(self, desc_a: MatLike, desc_b: MatLike) -> int:
        """Matches of a over b that pass the ratio test d1 < ratio · d2."""
        knn = self._bf.knnMatch(desc_a, desc_b, k=2)
        return sum(
            1 for m in knn if len(m) == 2 and m[0].distance < self.config.ratio * m[1].distance
        )

    def count_matches(self, crops_a: Sequence[Crop], crops_b: Sequence[Crop]) -> int:
        """Best ratio-test match count over all crop pairs of the two buffers."""
        descs_a = [d for d in map(self.cached_descriptors, crops_a) if d is not None]
        descs_b = [d for d in map(self.cached_descriptors, crops_b) if d is not None]
        return max((self.count_pair(a, b) for a in descs_a for b in descs_b), default=0)
