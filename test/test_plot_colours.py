"""No two series of a plot share a colour (Fig. 5 once gave two methods the same one)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from PIL import Image
from test_benchmark_report import rec

from oval_ros.benchmark.methods import METHODS
from oval_ros.benchmark.report import PALETTE, draw_goal_index_figure, series_colours


def test_series_colours_are_distinct_for_any_count() -> None:
    for count in range(1, 41):
        colours = series_colours(count)
        assert len(colours) == count and len(set(colours)) == count, count
    assert series_colours(len(PALETTE)) == list(PALETTE)


def test_goal_index_figure_of_every_method_has_one_colour_per_method(tmp_path: Path) -> None:
    records = [dataclasses.replace(rec("oval", "lifelong", k, k % 2 == 0, 0.3), method=m)
               for m in METHODS for k in range(3)]
    path = tmp_path / "fig5.png"
    assert draw_goal_index_figure(records, path)
    img = Image.open(path).convert("RGB")
    # The legend's swatch of series n: a 3 px line at y = 35 + 16 n + 6 from x = width - 120.
    swatches = [img.getpixel((img.width - 130 + 17, 35 + 16 * n + 6)) for n in range(len(METHODS))]
    assert len(set(swatches)) == len(METHODS), swatches
    assert (255, 255, 255) not in swatches
