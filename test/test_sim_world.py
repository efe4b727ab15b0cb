"""World data model and seeded generator: determinism, variety, geometry, navigability."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy import ndimage

from sim_bridge.catalog import CATEGORIES, ROOM_TYPES
from sim_bridge.world import World, boxes_overlap, part_aabb
from sim_bridge.world_generator import generate_world, small_world

SEEDS = (0, 1, 2, 3, 4)
ROBOT_R = 0.18
ROBOT_TOP = 1.22  # ground clearance + robot height of the default SimConfig


@pytest.fixture(scope="module")
def worlds() -> list[World]:
    return [generate_world(s) for s in SEEDS]


def test_same_seed_same_world_and_json_round_trip() -> None:
    a, b = generate_world(7), generate_world(7)
    assert a.to_json() == b.to_json()
    assert a.content_hash() == b.content_hash()
    assert World.from_json(a.to_json()) == a
    assert len(a.content_hash()) == 64


def test_different_seeds_differ(worlds: list[World]) -> None:
    assert len({w.content_hash() for w in worlds}) == len(worlds)


def test_variety_of_categories_and_room_types(worlds: list[World]) -> None:
    cats = set().union(*(w.categories() for w in worlds))
    types = {r.room_type for w in worlds for r in w.rooms}
    assert cats <= set(CATEGORIES) and len(cats) >= 30
    assert types <= set(ROOM_TYPES) and len(types) >= 6
    assert len(CATEGORIES) >= 30 and len(set(CATEGORIES)) == len(CATEGORIES)
    # common categories appear several times
    assert sum(len(w.objects_of("cup")) for w in worlds) >= 5


def test_kinds_and_levels() -> None:
    hotel = generate_world(3, kind="hotel", floors=2)
    assert hotel.kind == "hotel"
    assert [f.z for f in hotel.floors] == [0.0, 4.0]
    assert any(r.room_type == "corridor" for r in hotel.rooms)
    assert {o.floor for o in hotel.objects} == {0, 1}
    for o in hotel.objects:
        z0 = hotel.floor_z(o.floor)
        assert z0 - 1e-6 <= o.position[2] - o.size[2] / 2 < z0 + 2.6
    flat = generate_world(3, kind="apartment", floors=1)
    assert flat.kind == "apartment" and len(flat.floors) == 1
    assert any(len(generate_world(s).floors) == 2 for s in range(10))
    with pytest.raises(ValueError):
        generate_world(1, kind="castle")


def _all_worlds(worlds: list[World]) -> list[World]:
    return [*worlds, small_world()]


def test_no_object_overlaps_another_or_a_wall(worlds: list[World]) -> None:
    for w in _all_worlds(worlds):
        walls = [(wl.floor, part_aabb(wl.part)) for wl in w.walls]
        boxes = [(o, [part_aabb(p) for p in o.parts]) for o in w.objects]
        for i, (a, ab) in enumerate(boxes):
            for b, bb in boxes[i + 1:]:
                if a.floor == b.floor:
                    assert not any(boxes_overlap(x, y) for x in ab for y in bb), (w.name, a, b)
            for floor, wb in walls:
                if floor == a.floor:
                    assert not any(boxes_overlap(x, wb) for x in ab), (w.name, a)


def test_objects_sit_in_their_room_and_on_their_support(worlds: list[World]) -> None:
    for w in _all_worlds(worlds):
        ids = {o.instance_id for o in w.objects}
        assert ids == set(range(1, len(w.objects) + 1))
        for o in w.objects:
            room = w.room_at(o.position[0], o.position[1], o.floor)
            assert room is not None and room.room_id == o.room_id
            if o.supported_by is not None:
                parent = w.object_by_id(o.supported_by)
                assert parent is not None
                bottom = o.position[2] - o.size[2] / 2
                assert parent.position[2] - parent.size[2] / 2 < bottom <= (
                    parent.position[2] + parent.size[2] / 2 + 1e-6)
                # standing on a top part of the parent
                tops = [part_aabb(p)[1][2] for p in parent.parts]
                assert min(abs(t - bottom) for t in tops) < 1e-3


def _free_grid(w: World, floor: int, res: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    x0, y0, x1, y1 = w.floor_bounds(floor)
    xs = np.arange(x0 + res / 2, x1, res)
    ys = np.arange(y0 + res / 2, y1, res)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    free = np.ones(gx.shape, dtype=bool)
    z0 = w.floor_z(floor)
    parts = [wl.part for wl in w.walls if wl.floor == floor]
    parts += [p for o in w.objects if o.floor == floor for p in o.parts
              if part_aabb(p)[0][2] < z0 + ROBOT_TOP]
    for p in parts:
        lo, hi = part_aabb(p)
        dx = np.maximum(np.maximum(lo[0] - gx, gx - hi[0]), 0.0)
        dy = np.maximum(np.maximum(lo[1] - gy, gy - hi[1]), 0.0)
        free &= dx * dx + dy * dy > ROBOT_R**2
    return free, gx, gy


def test_every_room_connected_and_every_object_reachable(worlds: list[World]) -> None:
    res = 0.05
    for w in _all_worlds(worlds):
        for f in w.floors:
            free, gx, gy = _free_grid(w, f.index, res)
            labels, _ = ndimage.label(free)
            sizes = np.bincount(labels.ravel())
            sizes[0] = 0
            main = labels == int(np.argmax(sizes))
            for room in (r for r in w.rooms if r.floor == f.index):
                inside = (gx > room.x_min) & (gx < room.x_max) & (gy > room.y_min) & (
                    gy < room.y_max)
                assert (main & inside).any(), (w.name, room)
            for o in (o for o in w.objects if o.floor == f.index):
                near = np.zeros_like(main)
                for p in o.parts:
                    lo, hi = part_aabb(p)
                    dx = np.maximum(np.maximum(lo[0] - gx, gx - hi[0]), 0.0)
                    dy = np.maximum(np.maximum(lo[1] - gy, gy - hi[1]), 0.0)
                    near |= np.hypot(dx, dy) <= 1.0
                assert (near & main).any(), (w.name, o.category, o.instance_id)


def test_doorways_wide_enough() -> None:
    """Each wall line with a gap leaves >= 0.9 m between segment ends."""
    for w in (generate_world(2), small_world()):
        lines: dict[tuple[int, bool, float], list[tuple[float, float]]] = {}
        for wl in w.walls:
            lo, hi = part_aabb(wl.part)
            along_x = hi[0] - lo[0] > hi[1] - lo[1]
            coord = round((lo[1] if along_x else lo[0]), 3)
            span = (lo[0], hi[0]) if along_x else (lo[1], hi[1])
            lines.setdefault((wl.floor, along_x, coord), []).append(span)
        gaps = []
        for spans in lines.values():
            spans.sort()
            gaps += [b[0] - a[1] for a, b in itertools.pairwise(spans) if b[0] - a[1] > 1e-6]
        assert gaps and min(gaps) >= 0.9


def test_small_world_is_small_and_fixed() -> None:
    w = small_world()
    assert w == small_world()
    assert len(w.rooms) == 2 and len(w.objects) == 7
    assert w.floor_bounds(0) == (0.0, 0.0, 6.0, 4.0)
    assert w.room_at(1.0, 1.0, 0).room_type == "kitchen"  # type: ignore[union-attr]
    assert w.room_at(10.0, 1.0, 0) is None
    cup = w.objects_of("cup")[0]
    assert cup.supported_by == w.objects_of("cabinet")[0].instance_id
    assert math.isclose(cup.position[2] - cup.size[2] / 2, 0.9, abs_tol=1e-6)
