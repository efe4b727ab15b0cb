"""A uniform grid over the map plane: which entries lie near a point, in O(cells)."""

from __future__ import annotations

import math
from collections.abc import Iterator


class SpatialGrid:
    """Entry ids bucketed by the (x, y) cell of their position (``cell`` metres)."""

    def __init__(self, cell: float = 1.0) -> None:
        if cell <= 0.0:
            raise ValueError("cell size must be positive")
        self.cell = cell
        self._cells: dict[tuple[int, int], set[int]] = {}
        self._where: dict[int, tuple[int, int]] = {}

    def _key(self, x: float, y: float) -> tuple[int, int]:
        return (math.floor(x / self.cell), math.floor(y / self.cell))

    def put(self, entry_id: int, x: float, y: float) -> None:
        """Insert or move an entry."""
        key = self._key(x, y)
        old = self._where.get(entry_id)
        if old == key:
            return
        if old is not None:
            self._discard(entry_id, old)
        self._cells.setdefault(key, set()).add(entry_id)
        self._where[entry_id] = key

    def remove(self, entry_id: int) -> None:
        """Forget an entry (no error when unknown)."""
        old = self._where.pop(entry_id, None)
        if old is not None:
            self._discard(entry_id, old)

    def _discard(self, entry_id: int, key: tuple[int, int]) -> None:
        ids = self._cells[key]
        ids.discard(entry_id)
        if not ids:
            del self._cells[key]

    def clear(self) -> None:
        """Forget every entry."""
        self._cells.clear()
        self._where.clear()

    def near(self, x: float, y: float, radius: float) -> Iterator[int]:
        """Ids in every cell that overlaps the square of half-side ``radius`` around (x, y)
        (a superset of those within ``radius``; the caller checks distances)."""
        x0, y0 = self._key(x - radius, y - radius)
        x1, y1 = self._key(x + radius, y + radius)
        if (x1 - x0 + 1) * (y1 - y0 + 1) > len(self._cells):
            yield from self._where
            return
        for cx in range(x0, x1 + 1):
            for cy in range(y0, y1 + 1):
                yield from self._cells.get((cx, cy), ())
