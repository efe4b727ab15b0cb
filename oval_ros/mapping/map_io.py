"""Map files in the Nav2 map_saver format: a binary PGM image and a YAML description.

Trinary mode: free 254, occupied 0, unknown 205; the image's first row is the map's top
(largest y), so rows are flipped against the OccupancyGrid layout. Loading applies
Nav2's rule: p = (255 − v) / 255 (or v / 255 with negate), p > occupied_thresh →
occupied, p < free_thresh → free, else unknown.

The saved thresholds are fixed at 0.65 / 0.196, as Nav2's map_saver writes them in
trinary mode since ros-navigation/navigation2#5278: with free_thresh 0.25 the unknown
grey 205 (p = 0.196) would reload as free.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import yaml
from numpy.typing import NDArray

from oval_ros.mapping.obstacle_map import OccupancyExport

OCCUPIED_THRESH = 0.65
FREE_THRESH = 0.196
_FREE, _OCCUPIED, _UNKNOWN = 254, 0, 205


def write_pgm(path: Path, image: NDArray[np.uint8]) -> None:
    """Binary (P5) 8-bit PGM."""
    h, w = image.shape
    with open(path, "wb") as f:
        f.write(f"P5\n{w} {h}\n255\n".encode("ascii"))
        f.write(np.ascontiguousarray(image, dtype=np.uint8).tobytes())


def _tokens(data: bytes, count: int) -> tuple[list[int], int]:
    """The first ``count`` header integers of a PGM (skipping # comments), and the offset
    of the single whitespace byte that ends the header."""
    out: list[int] = []
    i = 2
    while len(out) < count:
        while i < len(data) and data[i : i + 1].isspace():
            i += 1
        if data[i : i + 1] == b"#":
            while i < len(data) and data[i : i + 1] not in (b"\n", b"\r"):
                i += 1
            continue
        j = i
        while j < len(data) and data[j : j + 1].isdigit():
            j += 1
        if j == i:
            raise ValueError("malformed PGM header")
        out.append(int(data[i:j]))
        i = j
    return out, i


def read_pgm(path: Path) -> NDArray[np.uint8]:
    """Read a binary (P5) 8-bit PGM."""
    data = Path(path).read_bytes()
    if data[:2] != b"P5":
        raise ValueError(f"{path}: not a binary PGM (P5)")
    (w, h, maxval), end = _tokens(data, 3)
    if maxval != 255:
        raise ValueError(f"{path}: only 8-bit PGM is supported (maxval {maxval})")
    pixels = np.frombuffer(data, dtype=np.uint8, count=w * h, offset=end + 1)
    return pixels.reshape(h, w).copy()


def save_map(occ: OccupancyExport, yaml_path: str | Path) -> Path:
    """Write ``<name>.yaml`` and ``<name>.pgm`` beside it; returns the YAML path."""
    yp = Path(yaml_path)
    pgm = yp.with_suffix(".pgm")
    data = np.asarray(occ.data)
    img = np.full(data.shape, _UNKNOWN, dtype=np.uint8)
    img[data == 0] = _FREE
    img[data == 100] = _OCCUPIED
    write_pgm(pgm, img[::-1])
    meta = {
        "image": pgm.name,
        "mode": "trinary",
        "resolution": float(occ.resolution),
        "origin": [float(occ.origin[0]), float(occ.origin[1]), 0.0],
        "negate": 0,
        "occupied_thresh": OCCUPIED_THRESH,
        "free_thresh": FREE_THRESH,
    }
    yp.write_text(yaml.safe_dump(meta, sort_keys=False), encoding="utf-8")
    return yp


def load_map(yaml_path: str | Path) -> OccupancyExport:
    """Read a map_server YAML + PGM (trinary mode) into ROS convention."""
    yp = Path(yaml_path)
    meta = yaml.safe_load(yp.read_text(encoding="utf-8"))
    if not isinstance(meta, dict):
        raise ValueError(f"{yp}: not a map YAML")
    for key in ("image", "resolution", "origin"):
        if key not in meta:
            raise ValueError(f"{yp}: missing '{key}'")
    mode = meta.get("mode", "trinary")
    if mode != "trinary":
        raise ValueError(f"{yp}: unsupported mode {mode!r}")
    res = float(meta["resolution"])
    origin = [float(v) for v in meta["origin"]]
    if not (math.isfinite(res) and res > 0) or not all(math.isfinite(v) for v in origin):
        raise ValueError(f"{yp}: bad resolution or origin")
    if len(origin) == 3 and origin[2] != 0.0:
        raise ValueError(f"{yp}: rotated map origins are not supported")
    img = read_pgm(yp.parent / meta["image"]).astype(np.float64)
    p = img / 255.0 if int(meta.get("negate", 0)) else (255.0 - img) / 255.0
    occ_t = float(meta.get("occupied_thresh", OCCUPIED_THRESH))
    free_t = float(meta.get("free_thresh", FREE_THRESH))
    data = np.full(img.shape, -1, dtype=np.int8)
    data[p < free_t] = 0
    data[p > occ_t] = 100
    return OccupancyExport(data[::-1].copy(), (origin[0], origin[1]), res)
