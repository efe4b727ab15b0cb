"""Memory descriptors of one detection: X (position), H (scene histogram), C (confidence).

Paper §III-C.2. Pixel convention: (u, v) = (column, row) with the pinhole model of
:mod:`oval_ros.geometry`; a box is (x_min, y_min, x_max, y_max), max exclusive, and its
centre pixel p̄_c is :attr:`oval_ros.detections.Detection.center`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np
from numpy.typing import NDArray

from oval_ros.geometry import CameraIntrinsics, FloatArray, backproject_pixels, transform_points

Box = tuple[int, int, int, int]


@dataclass(frozen=True)
class GeometryConfig:
    """How an object's position and extent are estimated from the depth points of its box.

    ``max_samples``: box pixels sampled on a regular grid (bounds the cost per detection).
    ``band_min`` / ``band_factor``: a pixel is on the object when its depth is within
    ``band_min + band_factor · w`` of the box's central depth D(p̄_c), w the larger side
    of the box in metres at that depth (background seen past the object's edges falls
    outside; an object seen end-on is deeper than wide, hence the factor 1).
    ``floor_clearance``: points less than this above the floor are the floor around the
    object's base, not the object (dropped when the floor height is known).
    ``low_pct`` / ``high_pct``: the robust span of the points along each map axis.
    ``border_px``: a box this close to the image border is truncated (its extent is a
    lower bound).
    ``near_pct``: the percentile of the box's depths that stands for the object when the
    box-centre pixel looks past it (see :func:`object_geometry`).
    """

    max_samples: int = 400
    band_min: float = 0.15
    band_factor: float = 1.0
    floor_clearance: float = 0.05
    low_pct: float = 5.0
    high_pct: float = 95.0
    border_px: int = 1
    near_pct: float = 25.0


@dataclass(frozen=True)
class DescriptorConfig:
    """Descriptor parameters.

    ``sigma`` (σ of the confidence, unit px·m⁻¹ because the exponent is
    px · m / px²): the paper names σ but prints no value. 10 px/m makes a centred box
    C = 1, a 0.5 m object a quarter-width off-centre in a 640 px, 79° HFOV image C ≈ 0.96
    at 1 m, 0.71 at 2 m and 0.07 at 4 m (the exponent grows as D³). The exponent scales
    as 1 / image resolution, so σ holds for images ``sigma_reference_width`` px wide and
    the store scales it by width / sigma_reference_width: the same view gives the same C
    at 320×240 and 640×480 (a deviation from the paper, which fixes one resolution).
    ``hist_bins``: (h, s, v) bins of H ∈ R^{H×S×V}; the paper prints none.
    ``depth_window``: half-size in px of the window whose median depth stands in for a
    hole at the centre pixel; ``inner_fraction``: the central fraction of the box used
    when the window has no valid depth either.
    """

    sigma: float = 10.0
    sigma_reference_width: int = 640
    hist_bins: tuple[int, int, int] = (8, 8, 4)
    depth_window: int = 2
    inner_fraction: float = 0.5
    geometry: GeometryConfig = field(default_factory=GeometryConfig)


@dataclass(frozen=True)
class ObjectGeometry:
    """Robust descriptors of one observed object, map frame, metres.

    ``position``: per-axis median of the object's depth points (X of the entry);
    ``extent``: the larger of its horizontal diagonal and its height (robust span);
    ``truncated``: the box touched the image border, so ``extent`` is a lower bound.
    """

    position: FloatArray
    extent: float
    truncated: bool


def box_center(box: Box) -> tuple[float, float]:
    """Box centre pixel p̄_c = (u, v), the convention of Detection.center."""
    return ((box[0] + box[2] - 1) / 2.0, (box[1] + box[3] - 1) / 2.0)


def _median_valid(patch: NDArray[np.floating]) -> float | None:
    valid = patch[np.isfinite(patch) & (patch > 0.0)]
    return float(np.median(valid)) if valid.size else None


def depth_at_box_centre(
    depth: NDArray[np.floating], box: Box, window: int = 2, inner_fraction: float = 0.5
) -> float | None:
    """D(p̄_c): depth at the box-centre pixel, robust to a hole (NaN, inf, 0) there.

    Falls back to the median of valid depths in a (2·window+1)² window around the centre,
    then to the median over the box's central ``inner_fraction`` region; None if neither
    holds a valid depth.
    """
    h, w = depth.shape
    u, v = box_center(box)
    col = min(max(round(u), 0), w - 1)
    row = min(max(round(v), 0), h - 1)
    centre = float(depth[row, col])
    if math.isfinite(centre) and centre > 0.0:
        return centre
    found = _median_valid(depth[max(row - window, 0): row + window + 1,
                                max(col - window, 0): col + window + 1])
    if found is not None:
        return found
    bw, bh = box[2] - box[0], box[3] - box[1]
    mx = int(bw * (1.0 - inner_fraction) / 2.0)
    my = int(bh * (1.0 - inner_fraction) / 2.0)
    return _median_valid(depth[max(box[1] + my, 0): min(box[3] - my, h),
                               max(box[0] + mx, 0): min(box[2] - mx, w)])


def object_position(
    depth: NDArray[np.floating],
    box: Box,
    intrinsics: CameraIntrinsics,
    t_map_optical: FloatArray,
    window: int = 2,
    inner_fraction: float = 0.5,
) -> FloatArray | None:
    """Positional descriptor X: the box-centre pixel p̄_c back-projected through depth.

    X = T_map_optical · D(p̄_c) · K⁻¹ [u, v, 1]ᵀ, in the map frame (metres), with D(p̄_c)
    from :func:`depth_at_box_centre`. None when the box has no valid depth.
    """
    d = depth_at_box_centre(depth, box, window, inner_fraction)
    if d is None:
        return None
    u, v = box_center(box)
    p_opt = backproject_pixels(np.array([u]), np.array([v]), np.array([d]), intrinsics)
    result: FloatArray = transform_points(t_map_optical, p_opt)[0]
    return result


def object_geometry(
    depth: NDArray[np.floating],
    box: Box,
    intrinsics: CameraIntrinsics,
    t_map_optical: FloatArray,
    depth_at_centre: float,
    config: GeometryConfig,
    floor_z: float | None = None,
) -> ObjectGeometry | None:
    """Position X and extent of the object in ``box`` from the box's depth points.

    The box-centre pixel alone (the paper's X) moves by decimetres between views of a
    large object and lands on the background when the centre misses a thin one; the median
    of the points whose depth lies within a band around the object's depth (D(p̄_c), or
    the box's near depths where the centre pixel looks past the object) does neither. Points
    within ``floor_clearance`` of ``floor_z`` (map z of the floor, when known) are dropped
    unless nothing else is left. None when no sampled pixel is on the object.
    """
    x0, y0, x1, y1 = box
    bw, bh = x1 - x0, y1 - y0
    step = max(1, math.ceil(math.sqrt(bw * bh / max(1, config.max_samples))))
    rows = np.arange(y0 + (bh - 1) % step // 2, y1, step)
    cols = np.arange(x0 + (bw - 1) % step // 2, x1, step)
    patch = np.asarray(depth[np.ix_(rows, cols)], dtype=np.float64)
    reference = _object_depth(patch, bw, bh, intrinsics, depth_at_centre, config)
    band = _depth_band(bw, bh, intrinsics, reference, config)
    on_object = np.isfinite(patch) & (np.abs(patch - reference) <= band)
    if not on_object.any():
        return None
    r_idx, c_idx = np.nonzero(on_object)
    p_opt = backproject_pixels(cols[c_idx].astype(np.float64), rows[r_idx].astype(np.float64),
                               patch[on_object], intrinsics)
    points = transform_points(t_map_optical, p_opt)
    if floor_z is not None:
        above = points[:, 2] >= floor_z + config.floor_clearance
        if above.any():
            points = points[above]
    position = np.median(points, axis=0)
    low, high = np.percentile(points, [config.low_pct, config.high_pct], axis=0)
    span = high - low
    extent = float(max(math.hypot(span[0], span[1]), span[2]))
    b = config.border_px
    truncated = x0 < b or y0 < b or x1 > intrinsics.width - b or y1 > intrinsics.height - b
    return ObjectGeometry(position, extent, truncated)


def _depth_band(bw: int, bh: int, intrinsics: CameraIntrinsics, depth: float,
                config: GeometryConfig) -> float:
    """Half-width (m) of the depth band of a box ``bw`` x ``bh`` px seen at ``depth``."""
    side_m = max(bw / intrinsics.fx, bh / intrinsics.fy) * depth
    return config.band_min + config.band_factor * side_m


def _object_depth(patch: NDArray[np.float64], bw: int, bh: int, intrinsics: CameraIntrinsics,
                  depth_at_centre: float, config: GeometryConfig) -> float:
    """The depth the object's points lie around: D(p̄_c), unless the centre pixel looks past
    the object (between a chair's legs, under a table) onto what is behind it. Then the
    nearest ``near_pct`` of the box's depths lies more than a band in front of D(p̄_c), and
    the median of the depths within a band of that percentile is taken instead: in a box,
    the object is in front of its background."""
    finite = patch[np.isfinite(patch)]
    if finite.size == 0:
        return depth_at_centre
    # "lower": a sample of the box, so the band around it is never empty.
    near = float(np.percentile(finite, config.near_pct, method="lower"))
    band = _depth_band(bw, bh, intrinsics, near, config)
    if near >= depth_at_centre - band:
        return depth_at_centre
    return float(np.median(finite[np.abs(finite - near) <= band]))


def hsv_histogram(rgb: NDArray[np.uint8], bins: tuple[int, int, int]) -> NDArray[np.float32]:
    """Scene descriptor H ∈ R^{H×S×V}: joint HSV histogram of the whole frame, sum 1.

    OpenCV's 8-bit HSV: hue in [0, 180), saturation and value in [0, 256).
    """
    hsv = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2HSV)
    hist = cv2.calcHist([hsv], [0, 1, 2], None, list(bins), [0, 180, 0, 256, 0, 256])
    total = float(hist.sum())
    out: NDArray[np.float32] = (hist / total).astype(np.float32)
    return out


def confidence(
    box: Box, depth_at_centre: float, image_size: tuple[int, int], sigma: float
) -> float:
    """C = exp(−σ · ‖p̄_c − p_c‖ · D(p̄_c) / A_b).

    p̄_c: box-centre pixel; p_c: image-centre pixel ((W−1)/2, (H−1)/2) for
    ``image_size`` = (W, H), in the same convention; D(p̄_c): depth there in metres;
    A_b: box area in px²; σ in px·m⁻¹ (see :class:`DescriptorConfig`).
    """
    width, height = image_size
    u, v = box_center(box)
    offset = math.hypot(u - (width - 1) / 2.0, v - (height - 1) / 2.0)
    area = (box[2] - box[0]) * (box[3] - box[1])
    if area <= 0:
        raise ValueError(f"box {box} has no area")
    return math.exp(-sigma * offset * depth_at_centre / area)


def histogram_intersection(h_i: NDArray[np.floating], h_j: NDArray[np.floating]) -> float:
    """Sim(H_i, H_j) = Σ min(H_i, H_j) over all bins; 1 for equal normalised histograms."""
    return float(np.minimum(h_i, h_j).sum())
