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

from oval_ros.geometry import FloatArray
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
