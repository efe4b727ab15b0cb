"""A 2-D grid of named layers that grows with the explored area around a stable origin.

Cells are addressed by global integer indices ``(ix, iy)`` = floor((xy - anchor) / res),
which never change when the storage grows; array storage is row-major with row = iy
(the nav_msgs/OccupancyGrid layout), so ``array[iy - oy, ix - ox]`` holds cell (ix, iy).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, DTypeLike, NDArray

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]


class GridLimitError(ValueError):
    """A write that would grow the grid beyond its largest allowed side."""


class GrowingGrid:
    """Layers of equal shape, re-allocated with a doubling margin when a write falls outside.

    ``layers`` maps a name to (dtype, fill value for unseen cells). ``max_side_m`` bounds
    each side of the storage, margins included: a write that would need more raises
    :class:`GridLimitError` and changes nothing (one hostile or corrupt pose 1e5 m away must
    not allocate gigabytes); the doubling margin is clipped to the bound.
    """

    def __init__(
        self,
        layers: dict[str, tuple[DTypeLike, float]],
        resolution: float,
        anchor: tuple[float, float] = (0.0, 0.0),
        margin_m: float = 2.0,
        max_side_m: float = math.inf,
    ) -> None:
        if not (math.isfinite(resolution) and resolution > 0.0):
            raise ValueError(f"resolution must be > 0, got {resolution}")
        if not all(math.isfinite(a) for a in anchor):
            raise ValueError(f"anchor must be finite, got {anchor}")
        self.resolution = float(resolution)
        self.anchor = (float(anchor[0]), float(anchor[1]))
        self.margin_cells = max(1, math.ceil(margin_m / resolution))
        if not max_side_m > 0.0:
            raise ValueError(f"max_side_m must be > 0, got {max_side_m}")
        self.max_side_m = float(max_side_m)
        self.max_side_cells = (math.inf if math.isinf(max_side_m)
                               else max(1, math.floor(max_side_m / resolution)))
        self._specs = {name: (np.dtype(dt), fill) for name, (dt, fill) in layers.items()}
        self.offset = (0, 0)  # global (ix, iy) of array[0, 0]
        self.layers: dict[str, NDArray[np.generic]] = {
            name: np.full((0, 0), fill, dtype=dt) for name, (dt, fill) in self._specs.items()
        }

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols) of every layer."""
        first = next(iter(self.layers.values()))
        return (int(first.shape[0]), int(first.shape[1]))

    @property
    def origin(self) -> tuple[float, float]:
        """World xy of the outer corner of array cell [0, 0] (the OccupancyGrid origin)."""
        return (
            self.anchor[0] + self.offset[0] * self.resolution,
            self.anchor[1] + self.offset[1] * self.resolution,
        )

    @property
    def nbytes(self) -> int:
        """Bytes held by all layers."""
        return sum(int(a.nbytes) for a in self.layers.values())

    def world_to_cell(self, xy: ArrayLike) -> IntArray:
        """World points (..., 2) → global cell indices (..., 2) as (ix, iy)."""
        p = np.asarray(xy, dtype=np.float64)
        anchor = np.asarray(self.anchor)
        return np.floor((p - anchor) / self.resolution).astype(np.int64)

    def cell_to_world(self, cells: ArrayLike) -> FloatArray:
        """Global cell indices (..., 2) → world xy of the cell centres."""
        c = np.asarray(cells, dtype=np.float64)
        return (c + 0.5) * self.resolution + np.asarray(self.anchor)

    def index_to_cell(self, rows: ArrayLike, cols: ArrayLike) -> IntArray:
        """Array indices → global cells (N, 2) as (ix, iy)."""
        r = np.asarray(rows, dtype=np.int64)
        c = np.asarray(cols, dtype=np.int64)
        return np.stack([c + self.offset[0], r + self.offset[1]], axis=-1)

    def cell_to_index(self, cells: ArrayLike) -> tuple[IntArray, IntArray]:
        """Global cells (..., 2) → (rows, cols) array indices (may lie outside the array)."""
        c = np.asarray(cells, dtype=np.int64)
        return c[..., 1] - self.offset[1], c[..., 0] - self.offset[0]

    def inside(self, cells: ArrayLike) -> NDArray[np.bool_]:
        """Mask of cells that lie in the current storage."""
        rows, cols = self.cell_to_index(cells)
        h, w = self.shape
        return (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)

    def ensure(self, min_cell: tuple[int, int], max_cell: tuple[int, int]) -> None:
        """Grow the storage so that the inclusive cell box [min_cell, max_cell] fits."""
        h, w = self.shape
        ox, oy = self.offset
        if h and w and min_cell[0] >= ox and min_cell[1] >= oy:
            if max_cell[0] < ox + w and max_cell[1] < oy + h:
                return
        if not h or not w:
            lo = (min_cell[0] - self.margin_cells, min_cell[1] - self.margin_cells)
            hi = (max_cell[0] + self.margin_cells, max_cell[1] + self.margin_cells)
        else:
            # Grow each side that overflows by at least half the current extent, so that
            # re-allocations happen O(log size) times while the robot explores outwards.
            grow_x = max(self.margin_cells, w // 2)
            grow_y = max(self.margin_cells, h // 2)
            lo = (
                min_cell[0] - grow_x if min_cell[0] < ox else ox,
                min_cell[1] - grow_y if min_cell[1] < oy else oy,
            )
            hi = (
                max_cell[0] + grow_x if max_cell[0] >= ox + w else ox + w - 1,
                max_cell[1] + grow_y if max_cell[1] >= oy + h else oy + h - 1,
            )
        if h and w:  # the box that must fit: the new cells and the current storage
            min_cell = (min(min_cell[0], ox), min(min_cell[1], oy))
            max_cell = (max(max_cell[0], ox + w - 1), max(max_cell[1], oy + h - 1))
        lo, hi = self._clip(lo, hi, min_cell, max_cell)
        new_h, new_w = hi[1] - lo[1] + 1, hi[0] - lo[0] + 1
        for name, (dt, fill) in self._specs.items():
            new = np.full((new_h, new_w), fill, dtype=dt)
            if h and w:
                r0, c0 = oy - lo[1], ox - lo[0]
                new[r0 : r0 + h, c0 : c0 + w] = self.layers[name]
            self.layers[name] = new
        self.offset = (lo[0], lo[1])

    def _clip(
        self, lo: tuple[int, int], hi: tuple[int, int], need_lo: tuple[int, int],
        need_hi: tuple[int, int],
    ) -> tuple[tuple[int, int], tuple[int, int]]:
        """The storage box [lo, hi] shrunk to max_side_cells per axis, still holding the
        needed box; GridLimitError when the needed box alone is too large."""
        limit = self.max_side_cells
        out_lo, out_hi = list(lo), list(hi)
        for axis in (0, 1):
            need = need_hi[axis] - need_lo[axis] + 1
            if need > limit:
                raise GridLimitError(
                    f"the map would span {need * self.resolution:.1f} m along "
                    f"{'xy'[axis]}, more than max {self.max_side_m:g} m")
            spare = limit - need
            if out_hi[axis] - out_lo[axis] + 1 > limit:  # split the margin evenly
                out_lo[axis] = need_lo[axis] - int(spare // 2)
                out_hi[axis] = need_hi[axis] + int(spare - spare // 2)
        return (out_lo[0], out_lo[1]), (out_hi[0], out_hi[1])

    def ensure_points(self, xy: FloatArray) -> None:
        """Grow the storage to cover world points (N, 2)."""
        if xy.size == 0:
            return
        # Per-column 1-D reductions: much faster than axis=0 on an (N, 2) array.
        lo = self.world_to_cell([xy[:, 0].min(), xy[:, 1].min()])
        hi = self.world_to_cell([xy[:, 0].max(), xy[:, 1].max()])
        self.ensure((int(lo[0]), int(lo[1])), (int(hi[0]), int(hi[1])))

    def reset(self) -> None:
        """Drop all storage (a new episode group)."""
        self.offset = (0, 0)
        self.layers = {
            name: np.full((0, 0), fill, dtype=dt) for name, (dt, fill) in self._specs.items()
        }


def nearest_true(
    mask: NDArray[np.bool_], row: int, col: int, max_radius: int
) -> tuple[int, int] | None:
    """The True cell of ``mask`` nearest (Euclidean) to (row, col), searching a window of
    ``max_radius`` cells; None when there is none."""
    h, w = mask.shape
    r0, r1 = max(row - max_radius, 0), min(row + max_radius + 1, h)
    c0, c1 = max(col - max_radius, 0), min(col + max_radius + 1, w)
    if r0 >= r1 or c0 >= c1:
        return None
    rr, cc = np.nonzero(mask[r0:r1, c0:c1])
    if rr.size == 0:
        return None
    d2 = (rr + r0 - row) ** 2 + (cc + c0 - col) ** 2
    k = int(np.argmin(d2))
    if d2[k] > max_radius * max_radius:
        return None
    return int(rr[k] + r0), int(cc[k] + c0)
