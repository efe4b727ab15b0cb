"""Evaluation ground truth: free space, geodesic distance vs brute force, success, SPL."""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest

from sim_bridge.ground_truth import (
    GroundTruthGrid,
    floor_ground_truth,
    free_space_grid,
    geodesic_distance_field,
    geodesic_distance_from_mask,
    is_success,
    shortest_path_length,
    spl,
    success_points,
)
from sim_bridge.world import Floor, ObjectInstance, Part, Room, Wall, World
from sim_bridge.world_generator import generate_world, small_world

GREY = (0.5, 0.5, 0.5, 1.0)


def box(x: float, y: float, z: float, hx: float, hy: float, hz: float, yaw: float = 0.0) -> Part:
    return Part("box", (x, y, z), (hx, hy, hz), yaw, GREY)


def obj(iid: int, category: str, parts: tuple[Part, ...], floor: int = 0) -> ObjectInstance:
    c = parts[0].center
    return ObjectInstance(
        iid, category, 0, floor, c, 0.0, (0.4, 0.4, 0.4), "grey", GREY[:3], parts, None
    )


def make_world(
    rooms: list[tuple[float, float, float, float]],
    walls: list[Part],
    objects: list[ObjectInstance],
    floors: int = 1,
) -> World:
    return World(
        "test",
        0,
        "hand",
        tuple(Floor(i, 4.0 * i) for i in range(floors)),
        tuple(
            Room(i, "office", f, *r, GREY[:3], GREY[:3])
            for f in range(floors)
            for i, r in enumerate(rooms)
        ),
        tuple(Wall(0, w) for w in walls),
        tuple(objects),
    )


def brute_force(free: np.ndarray, sources: list[tuple[int, int]], res: float) -> np.ndarray:
    """Plain Dijkstra over 8 neighbours; a diagonal step needs both side cells free."""
    rows, cols = free.shape
    dist = np.full(free.shape, np.inf)
    heap = [(0.0, s) for s in sources if free[s]]
    for _, s in heap:
        dist[s] = 0.0
    while heap:
        d, (r, c) = heapq.heappop(heap)
        if d > dist[r, c]:
            continue
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                nr, nc = r + dr, c + dc
                if (dr, dc) == (0, 0) or not (0 <= nr < rows and 0 <= nc < cols):
                    continue
                if not free[nr, nc]:
                    continue
                if dr and dc and not (free[r + dr, c] and free[r, c + dc]):
                    continue
                nd = d + res * (math.sqrt(2) if dr and dc else 1.0)
                if nd < dist[nr, nc] - 1e-12:
                    dist[nr, nc] = nd
                    heapq.heappush(heap, (nd, (nr, nc)))
    return dist


def test_geodesic_matches_brute_force_on_hand_made_grid() -> None:
    free = np.ones((8, 10), bool)
    free[1:7, 4] = False  # a wall with gaps at both ends
    free[3, 6:9] = False
    free[6, 7] = False
    free[5, 8] = False  # (5,8)/(6,7) form a diagonal pinch: no corner cutting through it
    grid = GroundTruthGrid(free, 0.0, 0.0, 0.1)
    sources = [(4, 1)]
    field = geodesic_distance_field(grid, [grid.cell_to_world(*sources[0])])
    expected = brute_force(free, sources, 0.1)
    np.testing.assert_allclose(field, expected)
    assert math.isinf(field[1, 4])  # blocked cell
    assert field[4, 5] > 0.5  # just behind the wall: must go around


def test_geodesic_matches_brute_force_on_random_grids() -> None:
    rng = np.random.default_rng(0)
    for _ in range(5):
        free = rng.random((25, 30)) > 0.3
        cells = [(int(rng.integers(25)), int(rng.integers(30))) for _ in range(3)]
        mask = np.zeros(free.shape, bool)
        for cell in cells:
            mask[cell] = True
        field = geodesic_distance_from_mask(GroundTruthGrid(free, 1.0, -2.0, 0.05), mask)
        np.testing.assert_allclose(field, brute_force(free, cells, 0.05))
        assert np.isinf(field).any() and np.isfinite(field).any()


def corridor(objects: list[ObjectInstance] | None = None) -> World:
    """A 10 x 1.2 m room with walls of 0.1 m along both long sides."""
    walls = [box(5.0, 0.05, 1.3, 5.0, 0.05, 1.3), box(5.0, 1.15, 1.3, 5.0, 0.05, 1.3)]
    return make_world([(0.0, 0.0, 10.0, 1.2)], walls, objects or [])


def test_straight_corridor_distance_is_euclidean() -> None:
    grid = free_space_grid(corridor(), 0)
    field = geodesic_distance_field(grid, [(9.0, 0.6)])
    row, col = grid.world_to_cell(1.0, 0.6)
    assert field[row, col] == pytest.approx(8.0, abs=grid.resolution)


def test_free_space_inflation_and_height_band() -> None:
    stool = Part("cylinder", (6.0, 0.6, 0.3), (0.1, 0.1, 0.3), 0.0, GREY)
    high_shelf = box(8.0, 0.6, 1.8, 0.2, 0.2, 0.1)  # above the 1.5 m band
    rug = box(1.5, 0.6, 0.005, 0.3, 0.3, 0.005)  # below the 0.02 m band
    world = corridor(
        [obj(2, "chair", (stool,)), obj(3, "bookshelf", (high_shelf,)), obj(4, "book", (rug,))]
    )
    grid = free_space_grid(world, 0)

    def free_at(x: float, y: float) -> bool:
        return bool(grid.free[grid.world_to_cell(x, y)])

    # Wall inner faces at y = 0.1 and 1.1: the centre needs >= 0.18 m clearance.
    # (Query points sit well inside cells so that the cell centres decide clearly.)
    assert free_at(1.0, 0.6) and free_at(1.0, 0.335) and not free_at(1.0, 0.26)
    assert not free_at(6.0, 0.6 + 0.21) and free_at(6.0 + 0.31, 0.6)
    assert free_at(8.0, 0.6) and free_at(1.5, 0.6)
    # A box turned by 45 deg: along its local x axis the face is 0.2 m from the centre,
    # along the map x axis the corner reaches 0.2 * cos 45 + 0.1 * sin 45 = 0.21 m.
    tilted = box(2.0, 2.0, 0.4, 0.2, 0.1, 0.4, yaw=math.pi / 4)
    open_room = make_world([(0.0, 0.0, 4.0, 4.0)], [], [obj(1, "desk", (tilted,))])
    g1 = free_space_grid(open_room, 0)
    ux, uy = math.cos(math.pi / 4), math.sin(math.pi / 4)
    assert not g1.free[g1.world_to_cell(2.0 + 0.30 * ux, 2.0 + 0.30 * uy)]
    assert g1.free[g1.world_to_cell(2.0 + 0.46 * ux, 2.0 + 0.46 * uy)]
    assert not g1.free[g1.world_to_cell(2.0 - 0.13 * uy, 2.0 + 0.13 * ux)]  # 0.03 m off side
    assert g1.free[g1.world_to_cell(2.0 - 0.33 * uy, 2.0 + 0.33 * ux)]  # 0.23 m off side
    outside = make_world([(0.0, 0.0, 2.0, 1.0), (3.0, 0.0, 5.0, 1.0)], [], [])
    g2 = free_space_grid(outside, 0)
    assert bool(g2.free[g2.world_to_cell(1.0, 0.5)]) and not g2.free[g2.world_to_cell(2.5, 0.5)]


def test_success_radius() -> None:
    target = box(5.0, 0.6, 0.4, 0.1, 0.1, 0.4)  # faces at x = 4.9 and 5.1
    world = corridor([obj(1, "trash can", (target,))])
    assert is_success(world, "trash can", 0, 5.1 + 0.9, 0.6)
    assert not is_success(world, "trash can", 0, 5.1 + 1.1, 0.6)
    assert is_success(world, "trash can", 0, 4.9 - 0.95, 0.6)
    assert not is_success(world, "cup", 0, 5.5, 0.6)
    points = success_points(world, "trash can", 0)
    assert len(points) > 0
    for x, y in points:
        assert is_success(world, "trash can", 0, float(x), float(y))
    # l from x = 1.0: walk to the first success cell, 4.9 - 1.0 = 3.9 m from the face.
    l_start = shortest_path_length(world, 0, (1.0, 0.6), "trash can")
    assert l_start == pytest.approx(3.9 - 1.0, abs=0.06)
    assert shortest_path_length(world, 0, (1.0, 0.6), "cup") == math.inf


def test_success_from_other_floor_does_not_count() -> None:
    target = box(5.0, 0.6, 4.4, 0.1, 0.1, 0.4)
    world = make_world([(0.0, 0.0, 10.0, 1.2)], [], [obj(1, "sink", (target,), floor=1)], 2)
    assert is_success(world, "sink", 1, 5.5, 0.6)
    assert not is_success(world, "sink", 0, 5.5, 0.6)


def test_detour_around_a_wall() -> None:
    # 6 x 6 room split by a wall at x = 3 with a 1 m doorway at the top (y 5..6).
    walls = [box(3.0, 2.5, 1.3, 0.05, 2.5, 1.3)]
    cup = box(5.0, 1.0, 0.5, 0.05, 0.05, 0.05)
    world = make_world([(0.0, 0.0, 6.0, 6.0)], walls, [obj(1, "cup", (cup,))])
    l_detour = shortest_path_length(world, 0, (1.0, 1.0), "cup")
    # Every path crosses x = 3 at y >= 5.18 (wall end + robot radius), then reaches the
    # success disc of radius 1.05 (1 m around the 5 cm half-width cup) centred on (5, 1).
    corner = (3.0, 5.0 + 0.18)
    shortest = math.hypot(corner[0] - 1.0, corner[1] - 1.0)
    shortest += math.hypot(5.0 - corner[0], 1.0 - corner[1]) - 1.05
    assert l_detour > shortest - 0.1
    # Upper bound: 8-connected (octile) lengths via a free cell next to the corner, less the
    # part of the last leg inside the disc.

    def octile(a: tuple[float, float], b: tuple[float, float]) -> float:
        dx, dy = abs(a[0] - b[0]), abs(a[1] - b[1])
        return max(dx, dy) + (math.sqrt(2) - 1) * min(dx, dy)

    via = (3.05, 5.25)
    assert l_detour < octile((1.0, 1.0), via) + octile(via, (5.0, 1.0)) - 1.0 + 0.15
    assert l_detour > 2.0 * (3.95 - 1.0)  # far longer than the straight shot


def test_snap_to_free_cell_near_a_wall() -> None:
    target = box(5.0, 0.6, 0.4, 0.1, 0.1, 0.4)
    world = corridor([obj(1, "trash can", (target,))])
    gt = floor_ground_truth(world, 0)
    assert floor_ground_truth(world, 0) is gt
    on_grid = gt.path_length_from("trash can", 1.0, 0.335)
    off_grid = gt.path_length_from("trash can", 1.0, 0.27)  # inside the inflated margin
    assert math.isfinite(off_grid) and off_grid == pytest.approx(on_grid, abs=0.1)
    assert gt.path_length_from("trash can", 1.0, -3.0) == math.inf


def test_spl() -> None:
    assert spl(True, 4.0, 4.0) == 1.0
    assert spl(True, 4.0, 10.0) == pytest.approx(0.4)
    assert spl(False, 4.0, 4.0) == 0.0
    assert spl(True, 4.0, 3.9) == 1.0  # p < l through discretisation: capped at 1
    assert spl(True, 0.0, 0.0) == 1.0
    with pytest.raises(ValueError):
        spl(True, math.inf, 3.0)


@pytest.mark.parametrize("world", [small_world(), generate_world(1)], ids=["small", "gen1"])
def test_geodesic_matches_brute_force_on_generated_world(world: World) -> None:
    gt = floor_ground_truth(world, 0)
    category = "sofa" if world.objects_of("sofa") else world.objects[0].category
    mask = gt.success_mask(category)
    sources = [(int(r), int(c)) for r, c in np.argwhere(mask)]
    field = gt.distance_to_goal(category)
    np.testing.assert_allclose(field, brute_force(gt.grid.free, sources, gt.grid.resolution))
    assert np.isfinite(field).mean() > 0.4  # most of the floor reaches the goal


def test_small_world_kitchen_reaches_living_room_sofa() -> None:
    world = small_world()
    grid = free_space_grid(world, 0)
    assert 0.3 < grid.free.mean() < 0.9
    # The fridge (front face at x ~ 0.8) blocks its cell; the kitchen centre is free.
    assert grid.free[grid.world_to_cell(1.6, 2.0)]
    assert not grid.free[grid.world_to_cell(*world.objects_of("fridge")[0].position[:2])]
    length = shortest_path_length(world, 0, (1.6, 2.0), "sofa")
    sofa = world.objects_of("sofa")[0]
    straight = math.hypot(sofa.position[0] - 1.6, sofa.position[1] - 2.0) - 1.0 - sofa.size[0] / 2
    assert straight - 0.1 < length < 2.0 * straight + 1.0
