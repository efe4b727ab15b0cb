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

With ``phi_at_candidate`` (ours; off by default: on the development seed it cost 4.1 SPL
points [0.1, 8.3] and no SR, and it lost the default mission's remote control, whose
strongest boxes were of a second remote 1.6 m behind the candidate) only boxes over the
candidate count: a box whose horizontal span, widened by ``candidate_margin`` · W, holds
the column the candidate's position projects to in that view (pinhole camera of field of
view ``hfov``; a view that does not face the candidate adds nothing). Without it a goal
seen anywhere in the 360° (through a doorway, in the next room) lets a wrong candidate
pass, and the STOP lands metres from the goal; with it that sighting only goes to the
memory, which turns it into a candidate of its own. For an entry that gained no
observation in the views it applies whatever the switch: that entry was in none of them,
so the goal boxes there are another object's.

The decision is S = ω·φ + (1 − ω)·C_i ≥ threshold and φ ≥ min_phi. Default threshold
0.4, our choice (the paper prints none and says its job is to filter out exceptionally low
scores): the memory's C_i of a small object stays low whatever the view (C decays with
1 / box area, and a "cup" sighting does not refresh a "tea cup" entry), so a cup seen
clearly in two or three of the 12 views (φ ≈ 0.9) with C_i ≈ 0 must pass, 0.5 · 0.9 = 0.45.

The sighting gate φ ≥ min_phi is ours, off by default (0, the paper's rule; the benchmark's
full method uses 0.2): by Eq. 6 alone an entry with C_i ≥ 0.8 passes with no sighting at
all, and C_i measures how central and large the box was, not whether its label was right
(a vase labelled "potted plant" once makes such an entry). It showed no paired gain on any
dataset seed (docs/method.md), and neither did verification as a whole, which is off in
the navigation's defaults too.

``approach_frames`` (ours, off by default): up close, a coffee table or a microwave on a
counter is under the camera's lower edge or cut by the image border in the 12 views, while
the frames of the approach saw it; their goal boxes over the candidate (within
``approach_range``) count as independent evidence, φ = 1 − (1 − φ_views)(1 − φ_approach).
It recovered such timeouts but let as many wrong candidates pass (no paired gain).

An entry that gained no observation during the views was in none of them (ours, not the
paper's), so the goal's absence from them says little: a low object under the camera's
lower edge from the stand-off (a 0.46 m trash can seen from 0.7 m by a camera at 0.88 m)
is the common case. The agent then looks again with the camera tilted down where the
base can tilt (``look_down``) and judges all views together; an entry still unseen is
rejected as before (a phantom, or an object hidden from both looks).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from oval_ros.detections import Detection
from oval_ros.geometry import wrap_angle
from oval_ros.goals.labels import normalise_label
from oval_ros.memory.kmp import names_head
from oval_ros.navigation.vision_endpoint import VisionEndpoint, VisionEndpointConfig
from oval_ros.robot import DEFAULT_ROBOT


@dataclass(frozen=True)
class VerificationConfig:
    """ω (paper: 0.5), the stop threshold on S, the sighting gate on φ, the evidence's
    reference box area as a fraction of the image, the number of views K (12 × 30° = 360°),
    whether a failed test at an entry in none of the views looks again with the camera
    tilted down (LOOK_DOWN / LOOK_UP: off for a base whose camera cannot tilt), the
    optional endpoint, and whether φ counts only boxes over the candidate (the margin as a
    fraction of the image width; the camera's field of view and heading on the base), and
    how many of the frames before the turn (taken within ``approach_range`` metres of the
    candidate) add their goal boxes over it to φ (0: the turn's views alone)."""

    omega: float = 0.5
    threshold: float = 0.4
    min_phi: float = 0.0
    area_ref_fraction: float = 0.003
    views: int = 12
    look_down: bool = True
    use_vision_endpoint: bool = False
    endpoint: VisionEndpointConfig = field(default_factory=VisionEndpointConfig)
    phi_at_candidate: bool = False
    candidate_margin: float = 0.08
    approach_frames: int = 0
    approach_range: float = 3.0
    hfov: float = DEFAULT_ROBOT.sensor.hfov
    camera_yaw: float = DEFAULT_ROBOT.camera.yaw


@dataclass(frozen=True)
class View:
    """One of the K views: its detections, image size and the base's pose (x, y, yaw) in
    the map when it was taken (None: unknown, every box counts)."""

    detections: tuple[Detection, ...]
    width: int
    height: int
    pose: tuple[float, float, float] | None = None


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


def candidate_column(view: View, at: tuple[float, float], hfov: float, camera_yaw: float
                     ) -> float | None:
    """The image column (px) the point ``at`` projects to in ``view`` (None: behind or
    outside the field of view, or the view's pose is unknown)."""
    if view.pose is None:
        return None
    x, y, yaw = view.pose
    bearing = wrap_angle(math.atan2(at[1] - y, at[0] - x) - yaw - camera_yaw)
    if abs(bearing) >= 0.5 * hfov:
        return None
    focal = 0.5 * view.width / math.tan(0.5 * hfov)
    return 0.5 * (view.width - 1) - focal * math.tan(bearing)  # left of the axis: smaller u


def detection_evidence(views: Sequence[View], terms: Sequence[str], area_ref_fraction: float,
                       over: Callable[[View, Detection], bool] | None = None) -> float:
    """φ({V_k}) from detections: 1 − Π_i (1 − w_i) over the goal's boxes in all views
    (only those ``over`` accepts, when given)."""
    miss = 1.0
    for view in views:
        for det in view.detections:
            if label_matches(det.label, terms) and (over is None or over(view, det)):
                miss *= 1.0 - detection_weight(det, view.width, view.height, area_ref_fraction)
    return 1.0 - miss


def over_point(at: tuple[float, float], config: VerificationConfig
               ) -> Callable[[View, Detection], bool]:
    """Whether a box's horizontal span, widened by the margin, holds ``at``'s column."""
    def accepts(view: View, det: Detection) -> bool:
        u = candidate_column(view, at, config.hfov, config.camera_yaw)
        if u is None:
            return False
        margin = config.candidate_margin * view.width
        return det.box[0] - margin <= u <= det.box[2] - 1 + margin
    return accepts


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


def approach_evidence(approach: Sequence[View], terms: Sequence[str], at: tuple[float, float],
                      config: VerificationConfig) -> float:
    """φ of the frames taken on the way to the candidate: goal boxes over ``at`` in those
    no farther than ``approach_range`` from it (a view of unknown pose adds nothing)."""
    near = [v for v in approach if v.pose is not None
            and math.hypot(v.pose[0] - at[0], v.pose[1] - at[1]) <= config.approach_range]
    return detection_evidence(near, terms, config.area_ref_fraction, over_point(at, config))


def combined_evidence(*phis: float) -> float:
    """Independent pieces of evidence by noisy-or: 1 − Π (1 − φ_j)."""
    return 1.0 - math.prod(1.0 - p for p in phis)


def verify(
    views: Sequence[View],
    goal: str,
    synonyms: Sequence[str],
    confidence: float,
    config: VerificationConfig,
    endpoint: VisionEndpoint | None = None,
    images: Sequence[NDArray[np.uint8]] = (),
    seen: bool = True,
    at: tuple[float, float] | None = None,
    approach: Sequence[View] = (),
) -> VerificationResult:
    """φ from the endpoint when configured and it answers, else from the detections (over
    the candidate at ``at`` with ``phi_at_candidate``) together with the ``approach``
    frames' boxes over the candidate (:func:`approach_evidence`); then S and the decision
    (:func:`passes`). ``images`` are the views' RGB frames (endpoint only); ``seen``:
    whether the entry was observed in any of the views (kept in the result)."""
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
        # An entry that gained no observation in the views was in none of them: goal boxes
        # elsewhere are another object's, never evidence for this one.
        strict = config.phi_at_candidate or not seen
        over = over_point(at, config) if strict and at is not None else None
        phi = detection_evidence(views, terms, config.area_ref_fraction, over)
        if approach and at is not None:
            phi = combined_evidence(phi, approach_evidence(approach, terms, at, config))
    score = verification_score(phi, confidence, config.omega)
    return VerificationResult(phi, source, score, passes(phi, score, config), confidence, note,
                              seen)
