"""Verification on arrival at a memory candidate (paper §III-D, Eq. 6).

After a 360° turn the agent holds K views {V_k}. φ, the probability that the goal is in
them, comes by default from the labeller's own detections over the K views (the paper asks
GPT-4o; :mod:`oval_ros.navigation.vision_endpoint` is that optional backend):

    w_i = score_i · min(1, area_i / (a_ref · W · H))     for each detection i whose label
                                                          holds the goal or a synonym
    φ   = 1 − Π_i (1 − w_i)                               (noisy-or over all K views)

so one large confident box gives φ ≈ its score, a small or far box counts in proportion to
its area, and repeated sightings add up. Labels and terms are normalised like memory
labels and matched with the memory's word-boundary KMP ("cup" ≠ "cupboard").

The decision is S = ω·φ + (1 − ω)·C_i ≥ threshold and φ ≥ min_phi. Default threshold
0.4, our choice (the paper prints none and says its job is to filter out exceptionally low
scores): the memory's C_i of a small object stays low whatever the view (C decays with
1 / box area, and a "cup" sighting does not refresh a "tea cup" entry), so a cup seen
clearly in two or three of the 12 views (φ ≈ 0.9) with C_i ≈ 0 must pass, 0.5 · 0.9 = 0.45.

The sighting gate φ ≥ min_phi (default 0.2) is ours: by Eq. 6 alone an entry with C_i ≥ 0.8
passes with no sighting at all, and C_i measures how central and large the box was, not
whether its label was right. A wrong label (the labeller calls a vase "potted plant" now
and then) makes an entry with a high C_i that then passed with the goal nowhere in the 12
views. min_phi = 0 is the paper's rule.

An entry that gained no observation during the views was in none of them (ours, not the
paper's), so the goal's absence from them says little: a low object under the camera's
lower edge from the stand-off (a 0.46 m trash can seen from 0.7 m by a camera at 0.88 m)
is the common case. The agent then looks again with the camera tilted down where the
base can tilt (``look_down``) and judges all views together; an entry still unseen is
rejected as before (a phantom, or an object hidden from both looks).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from oval_ros.detections import Detection
from oval_ros.goals.labels import normalise_label
from oval_ros.memory.kmp import names_head
from oval_ros.navigation.vision_endpoint import VisionEndpoint, VisionEndpointConfig


@dataclass(frozen=True)
class VerificationConfig:
    """ω (paper: 0.5), the stop threshold on S, the sighting gate on φ, the evidence's
    reference box area as a fraction of the image, the number of views K (12 × 30° = 360°),
    whether a failed test at an entry in none of the views looks again with the camera
    tilted down (LOOK_DOWN / LOOK_UP: off for a base whose camera cannot tilt) and the
    optional endpoint."""

    omega: float = 0.5
    threshold: float = 0.4
    min_phi: float = 0.2
    area_ref_fraction: float = 0.003
    views: int = 12
    look_down: bool = True
    use_vision_endpoint: bool = False
    endpoint: VisionEndpointConfig = field(default_factory=VisionEndpointConfig)


@dataclass(frozen=True)
class View:
    """One of the K views: its detections and image size (and the frame for an endpoint)."""

    detections: tuple[Detection, ...]
    width: int
    height: int


@dataclass(frozen=True)
class VerificationResult:
    """φ, its source ("detections" or "endpoint"), S, the decision, the C_i used, a note
    on why the endpoint was not used when it was asked for, and whether the entry was
    observed in any of the views."""

    phi: float
    source: str
    score: float
    passed: bool
    confidence: float = 0.0
    note: str = ""
    seen: bool = True


def goal_terms(goal: str, synonyms: Sequence[str]) -> list[str]:
    """The goal and its synonyms, normalised like labels, de-duplicated, empties dropped."""
    terms: list[str] = []
    for t in (normalise_label(s) for s in [goal, *synonyms]):
        if t and t not in terms:
            terms.append(t)
    return terms


def label_matches(label: str, terms: Sequence[str]) -> bool:
    """Whether a normalised term is the head of a detection label (as the memory query)."""
    norm = normalise_label(label)
    return any(names_head(norm, t) for t in terms)


def detection_weight(det: Detection, width: int, height: int, area_ref_fraction: float
                     ) -> float:
    """w_i = score_i · min(1, area_i / A_ref), A_ref = area_ref_fraction · W · H (px²)."""
    a_ref = area_ref_fraction * width * height
    return max(0.0, min(1.0, det.score)) * min(1.0, det.area / a_ref)


def detection_evidence(views: Sequence[View], terms: Sequence[str], area_ref_fraction: float
                       ) -> float:
    """φ({V_k}) from detections: 1 − Π_i (1 − w_i) over the goal's boxes in all views."""
    miss = 1.0
    for view in views:
        for det in view.detections:
            if label_matches(det.label, terms):
                miss *= 1.0 - detection_weight(det, view.width, view.height, area_ref_fraction)
    return 1.0 - miss


def verification_score(phi: float, confidence: float, omega: float) -> float:
    """S = ω · φ({V_k}) + (1 − ω) · C_i (paper Eq. 6)."""
    return omega * phi + (1.0 - omega) * confidence


def passes(phi: float, score: float, config: VerificationConfig) -> bool:
    """STOP iff S ≥ threshold (Eq. 6's test) and φ ≥ min_phi (the sighting gate)."""
    return score >= config.threshold and phi >= config.min_phi


def describe(result: VerificationResult) -> str:
    """One log line: the decision, φ and its source, C_i and S (and an unseen entry)."""
    line = (f"verification {'passed' if result.passed else 'failed'}: phi {result.phi:.2f} "
            f"({result.source}), C {result.confidence:.2f}, S {result.score:.2f}")
    notes = [n for n in (result.note, "" if result.seen else "the entry was in none of the "
                         "views") if n]
    return "; ".join([line, *notes])


def verify(
    views: Sequence[View],
    goal: str,
    synonyms: Sequence[str],
    confidence: float,
    config: VerificationConfig,
    endpoint: VisionEndpoint | None = None,
    images: Sequence[NDArray[np.uint8]] = (),
    seen: bool = True,
) -> VerificationResult:
    """φ from the endpoint when configured and it answers, else from the detections; then
    S and the decision (:func:`passes`). ``images`` are the views' RGB frames (endpoint only);
    ``seen``: whether the entry was observed in any of the views (kept in the result)."""
    terms = goal_terms(goal, synonyms)
    phi: float | None = None
    source, note = "detections", ""
    if config.use_vision_endpoint:
        if endpoint is None:
            note = "vision endpoint requested but none given"
        else:
            answer = endpoint.probability(images, goal, synonyms)
            phi, note = answer.probability, answer.error
            if phi is not None:
                source = "endpoint"
    if phi is None:
        phi = detection_evidence(views, terms, config.area_ref_fraction)
    score = verification_score(phi, confidence, config.omega)
    return VerificationResult(phi, source, score, passes(phi, score, config), confidence, note,
                              seen)
