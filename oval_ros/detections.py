"""The labeller's output as plain data: what every open-vocabulary detector gives (no ROS)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Detection:
    """One labelled box in an image.

    ``box`` is (x_min, y_min, x_max, y_max) in pixels, max exclusive, so the box area is
    (x_max - x_min) * (y_max - y_min). ``score`` is the detector's confidence in [0, 1].
    """

    label: str
    score: float
    box: tuple[int, int, int, int]

    @property
    def area(self) -> int:
        """Box area in px²."""
        return max(0, self.box[2] - self.box[0]) * max(0, self.box[3] - self.box[1])

    @property
    def center(self) -> tuple[float, float]:
        """Box centre pixel (u, v)."""
        return ((self.box[0] + self.box[2] - 1) / 2.0, (self.box[1] + self.box[3] - 1) / 2.0)
