"""Instance matching of a new observation j against a stored entry i (paper §III-C.3).

The paper's screening score is S_m = λ_H·Sim(H_i, H_j) − λ_X·Sigmoid(k‖X_i − X_j‖) with
λ_H = λ_X = 0.5, k = 8, τ_l = 0.2, τ_u = 0.8. As printed it cannot work: Sim ≤ 1 and
Sigmoid(x ≥ 0) ≥ 0.5, so S_m ≤ 0.25 < τ_u and "same instance without feature matching" is
unreachable; S_m may also be negative.

Normalisation used here, which keeps the meaning (more similar scene → higher, farther
apart → lower, same weights) and makes both thresholds reachable:

* the sigmoid is centred, s(d) = 2·Sigmoid(k·d) − 1 = tanh(k·d / 2) ∈ [0, 1), so two
  observations at the same place pay no positional penalty;
* the score is rescaled to [0, 1]: S_m = (λ_H·Sim − λ_X·s(d) + λ_X) / (λ_H + λ_X), i.e.
  the weighted mean of the scene similarity and the positional proximity 1 − s(d).

With the paper's constants (d in metres) the same scene (Sim = 1) gives S_m > τ_u = 0.8
only within ≈ 0.10 m, S_m ≈ 0.5·Sim beyond ≈ 0.6 m (so a different room, Sim < 0.4, is a
new instance below τ_l), and the band in between goes to local-feature matching of the
crops, same instance iff at least τ_M matches.

Only entries whose normalised label equals the new label are candidates: the paper
matches "for the label S_j that does exist in C", and a different word is a different
memory entry even when it names the same thing (synonyms are resolved at query time).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from oval_ros.geometry import CameraIntrinsics, FloatArray
from oval_ros.memory.descriptors import histogram_intersection


@dataclass(frozen=True)
class MatchConfig:
    """Matching constants; defaults are the paper's (τ_M: see the features module)."""

    lambda_h: float = 0.5
    lambda_x: float = 0.5
    k: float = 8.0
    tau_l: float = 0.2
    tau_u: float = 0.8
    tau_m: int = 20
    max_feature_candidates: int = 3


class Decision(Enum):
    """Outcome of the S_m screening."""

    SAME = "same"
    NEW = "new"
    AMBIGUOUS = "ambiguous"


def centred_sigmoid(x: float) -> float:
    """2·Sigmoid(x) − 1 = tanh(x / 2): 0 at x = 0, → 1 as x → ∞."""
    return math.tanh(x / 2.0)


def similarity_score(
    h_i: NDArray[np.floating],
    h_j: NDArray[np.floating],
    x_i: FloatArray,
    x_j: FloatArray,
    config: MatchConfig,
) -> float:
    """S_m = (λ_H·Sim(H_i, H_j) − λ_X·(2·Sigmoid(k‖X_i − X_j‖) − 1) + λ_X) / (λ_H + λ_X).

    H: scene histograms (sum 1), X: positions in metres, k in m⁻¹; S_m ∈ [0, 1]
    (normalisation argued in the module docstring).
    """
    sim = histogram_intersection(h_i, h_j)
    dist = float(np.linalg.norm(np.asarray(x_i) - np.asarray(x_j)))
    raw = config.lambda_h * sim - config.lambda_x * centred_sigmoid(config.k * dist)
    return (raw + config.lambda_x) / (config.lambda_h + config.lambda_x)


def screen(score: float, config: MatchConfig) -> Decision:
    """S_m > τ_u → same instance; S_m < τ_l → new; τ_l ≤ S_m ≤ τ_u → feature matching."""
    if score > config.tau_u:
        return Decision.SAME
    if score < config.tau_l:
        return Decision.NEW
    return Decision.AMBIGUOUS


class AssociationMode(Enum):
    """How observations find their entry: ``INSTANCE`` (ours, the default) associates by
    where and how big the object is, whatever its label; ``PAPER`` is the paper's S_m
    screening among entries of the same label."""

    INSTANCE = "instance"
    PAPER = "paper"


@dataclass(frozen=True)
class AssociationConfig:
    """Label-free instance association of observation j with entry i (all lengths m).

    Same object when the centres are within the gate ``gate_min + gate_factor · e`` (e the
    smaller extent; the entry's when j's box was truncated), the sizes are within
    ``max_size_ratio`` of each other, the scene descriptors agree (the best Sim(H) over
    the entry's views is at least ``scene_min``: a view of another room) and the frame
    does not show a surface in front of the entry's X by more than half its extent plus
    ``occlusion_margin`` (:func:`occluded`: objects on either side of a wall are near in
    space, but from where j is seen the wall hides i). Within ``band_factor`` gates, with
    the rest agreeing, the local-feature matcher decides (the paper's τ_M band); farther is
    a new object. After a merge, entries that now pass the same test against the merged
    one are absorbed into it (views of one object that started apart).
    """

    mode: AssociationMode = AssociationMode.INSTANCE
    gate_min: float = 0.15
    gate_factor: float = 0.5
    max_size_ratio: float = 4.0
    scene_min: float = 0.1
    band_factor: float = 2.0
    occlusion_margin: float = 0.1


def association_gate(extent_i: float, extent_j: float, j_truncated: bool,
                     config: AssociationConfig) -> float:
    """Largest centre distance of one object's views: gate_min + gate_factor · e (m)."""
    size = extent_i if j_truncated else min(extent_i, extent_j)
    return config.gate_min + config.gate_factor * max(0.0, size)


def sizes_compatible(extent_i: float, i_exact: bool, extent_j: float, j_truncated: bool,
                     config: AssociationConfig) -> bool:
    """Whether two extents can be one object: within ``max_size_ratio`` of each other; a
    truncated view (a lower bound) only must not be much larger, an entry known only from
    truncated views only must not be much smaller. Unknown (0) extents always fit."""
    if extent_i <= 0.0 or extent_j <= 0.0:
        return True
    rho = config.max_size_ratio
    if j_truncated:
        return extent_j <= rho * extent_i if i_exact else True
    if not i_exact:
        return extent_i <= rho * extent_j
    return max(extent_i, extent_j) <= rho * min(extent_i, extent_j)


def scene_similarity(views: list[NDArray[np.float32]], h_j: NDArray[np.floating]) -> float:
    """max over the entry's views of Sim(H_view, H_j) (histogram intersection)."""
    return max((histogram_intersection(v, h_j) for v in views), default=0.0)


def association_score(sim: float, distance: float, gate: float, config: MatchConfig
                      ) -> float:
    """The paper's weighting of scene similarity and nearness, nearness measured in gates:
    (λ_H·Sim + λ_X·(1 − d / gate)) / (λ_H + λ_X); ranks the entries that pass the gate."""
    near = 1.0 - distance / gate
    return (config.lambda_h * sim + config.lambda_x * near) / (config.lambda_h + config.lambda_x)


def occluded(point: FloatArray, depth: NDArray[np.floating], intrinsics: CameraIntrinsics,
             t_map_optical: FloatArray, margin: float) -> bool:
    """Whether a remembered position X lies behind what this frame sees along its ray.

    X is projected into the image; when the frame's depth there (median of a 3x3 window's
    finite values) is nearer than X's own depth by more than ``margin`` (m), a surface
    stands in front of X: an object seen in this frame cannot be the one at X. Points
    behind the camera, outside the image or with no finite depth give no evidence (False).
    """
    rot, trans = t_map_optical[:3, :3], t_map_optical[:3, 3]
    p = rot.T @ (np.asarray(point[:3], dtype=np.float64) - trans)
    if p[2] <= 1e-6:
        return False
    u = intrinsics.fx * p[0] / p[2] + intrinsics.cx
    v = intrinsics.fy * p[1] / p[2] + intrinsics.cy
    col, row = round(u), round(v)
    if not (0 <= col < intrinsics.width and 0 <= row < intrinsics.height):
        return False
    window = depth[max(row - 1, 0): row + 2, max(col - 1, 0): col + 2]
    finite = window[np.isfinite(window)]
    return bool(finite.size) and float(np.median(finite)) < p[2] - margin
