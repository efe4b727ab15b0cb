"""The searched-area model and the viewpoints over unsearched space (no ROS)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from oval_ros.mapping.obstacle_map import ObstacleMap, OccupancyExport
from oval_ros.mapping.scoring import CooccurrenceTable, ScoringConfig
from oval_ros.navigation.searched import (
    DEFAULT_SIZES,
    ObjectSizes,
    SearchedArea,
    SearchedConfig,
    ViewpointConfig,
    choose_viewpoint,
    recognition_range,
)

RES = 0.05


def room_map(wall_x: float | None = 1.0, unknown_x: float = 2.5) -> ObstacleMap:
    """A 10 m x 10 m explored floor (origin -5, -5), a wall along x = ``wall_x`` and
    nothing known beyond ``unknown_x``."""
    data = np.zeros((200, 200), np.int8)
    if wall_x is not None:
        data[:, int((wall_x + 5.0) / RES)] = 100
    data[:, int((unknown_x + 5.0) / RES):] = -1
    return ObstacleMap.from_occupancy(OccupancyExport(data, (-5.0, -5.0), RES))


def value_at(layer: np.ndarray, omap: ObstacleMap, x: float, y: float) -> float:
    r, c = omap.world_to_index(np.array([x, y]))
    return float(layer[int(r), int(c)])


def look_around(area: SearchedArea, omap: ObstacleMap, x: float = 0.0, y: float = 0.0) -> None:
    for k in range(12):
        area.observe(x, y, k * math.pi / 6, omap)


def test_recognition_range_grows_with_size_and_is_capped_by_the_depth_range() -> None:
    cfg = SearchedConfig()
    cup, book, bed = (recognition_range(s, 160, 120, cfg) for s in (0.09, 0.2, 1.0))
    assert cup < book < bed == cfg.max_range
    # f / sqrt(W H) does not depend on the resolution, only on the field of view.
    assert recognition_range(0.2, 640, 480, cfg) == pytest.approx(book)
    narrow = SearchedConfig(hfov=math.radians(40.0))
    assert recognition_range(0.2, 160, 120, narrow) > book
    with pytest.raises(ValueError):
        SearchedConfig(min_box_fraction=0.0)


def test_rays_stop_at_the_first_obstacle_and_at_unknown_space() -> None:
    omap, area = room_map(), SearchedArea()
    look_around(area, omap)
    seen = area.seen_at(omap)
    assert value_at(seen, omap, 0.5, 0.0) == pytest.approx(0.5, abs=RES)
    assert value_at(seen, omap, 1.0, 0.0) < math.inf  # the wall itself is seen
    assert value_at(seen, omap, 1.5, 0.0) == math.inf  # behind it
    assert value_at(seen, omap, -4.0, 0.0) == pytest.approx(4.0, abs=RES)
    # Nearer views keep the smaller distance.
    area.observe(-3.5, 0.0, math.pi, omap)
    assert value_at(area.seen_at(omap), omap, -4.0, 0.0) == pytest.approx(0.5, abs=RES)


def test_a_view_covers_its_field_of_view_only() -> None:
    omap, area = room_map(wall_x=None), SearchedArea()
    area.observe(0.0, 0.0, 0.0, omap)  # looking along +x
    seen = area.seen_at(omap)
    assert value_at(seen, omap, 2.0, 0.0) < math.inf
    assert value_at(seen, omap, -2.0, 0.0) == math.inf
    assert value_at(seen, omap, 0.0, 2.0) == math.inf  # 90° off the axis, beyond hfov / 2


def test_a_small_object_is_searched_only_near_a_large_one_farther() -> None:
    omap, area = room_map(wall_x=None), SearchedArea()
    look_around(area, omap)
    cfg = area.config
    cup = area.unsearched(omap, recognition_range(0.09, 160, 120, cfg))
    bed = area.unsearched(omap, recognition_range(1.0, 160, 120, cfg))
    assert value_at(cup, omap, 0.5, 0.0) == 0 and value_at(cup, omap, -3.0, 0.0) == 1
    assert value_at(bed, omap, -3.0, 0.0) == 0
    assert cup.sum() > bed.sum()
    area.clear()
    assert value_at(area.unsearched(omap, 5.0), omap, 0.5, 0.0) == 1


def test_non_finite_poses_are_ignored() -> None:
    omap, area = room_map(), SearchedArea()
    area.observe(math.nan, 0.0, 0.0, omap)
    area.observe(0.0, 0.0, math.inf, omap)
    assert not np.isfinite(area.seen_at(omap)).any()


def test_the_size_table_knows_the_lexicon_concepts_and_refuses_nonsense(tmp_path) -> None:
    sizes = ObjectSizes.load(0.15, DEFAULT_SIZES)
    assert sizes.of("cup") < sizes.of("book") < sizes.of("bed")
    assert sizes.of("zorblax") == 0.15
    bad = tmp_path / "sizes.yaml"
    bad.write_text("sizes: {cup: -1}\n")
    with pytest.raises(ValueError):
        ObjectSizes.load(0.15, bad)


def viewpoint(omap: ObstacleMap, unsearched: np.ndarray, objects: list, visited: list,
              goal: str = "cup") -> tuple[float, float] | None:
    path = np.zeros(omap.obstacle.shape)  # every cell reachable at no cost
    found = choose_viewpoint(omap, unsearched, 1.0, path, objects, goal,
                             CooccurrenceTable.load(), ScoringConfig(), visited,
                             ViewpointConfig())
    return None if found is None else found.xy


def test_viewpoints_go_where_the_unsearched_space_and_the_goals_context_are() -> None:
    omap, area = room_map(wall_x=None, unknown_x=4.5), SearchedArea()
    look_around(area, omap, -3.0, 0.0)
    unsearched = area.unsearched(omap, 1.0)
    xy = viewpoint(omap, unsearched, [], [])
    assert xy is not None and math.hypot(xy[0] + 3.0, xy[1]) > 1.0  # not where it looked
    # A kitchen counterpart of the goal pulls the choice towards it (o_s).
    pulled = viewpoint(omap, unsearched, [((3.0, 3.0), "kettle")], [])
    assert pulled is not None and math.hypot(pulled[0] - 3.0, pulled[1] - 3.0) < 1.0
    # Visited viewpoints are not chosen again; nothing unsearched, no viewpoint.
    again = viewpoint(omap, unsearched, [((3.0, 3.0), "kettle")], [pulled])
    assert again is not None and math.hypot(again[0] - pulled[0], again[1] - pulled[1]) > 1.0
    assert viewpoint(omap, np.zeros_like(unsearched), [], []) is None
