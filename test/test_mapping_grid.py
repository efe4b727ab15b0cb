"""Growing grid, obstacle map from analytic depth, occupancy export and map files."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from oval_ros.geometry import CameraIntrinsics, camera_pose_matrix
from oval_ros.mapping.grid import GridLimitError, GrowingGrid
from oval_ros.mapping.map_io import load_map, read_pgm, save_map
from oval_ros.mapping.obstacle_map import ObstacleMap, ObstacleMapConfig
from oval_testing.synthetic import Wall, box_room, look_around, render_depth, wall_cells

K = CameraIntrinsics.from_hfov(320, 240, math.radians(79.0))
# Walls on cell centres (x = -1.975 ...) so a wall never straddles two cells by rounding.
ROOM = box_room(-1.975, -1.975, 4.0, 1.0)
POSES = [(0.01, 0.01), (-1.0, -1.0), (1.0, 1.0), (-1.0, 1.0), (1.0, -1.0)]


@pytest.fixture(scope="module")
def room_map() -> ObstacleMap:
    m = ObstacleMap()
    look_around(m.integrate, ROOM, K, POSES)
    return m


def _cells(m: ObstacleMap, layer: np.ndarray) -> set[tuple[int, int]]:
    rows, cols = np.nonzero(layer)
    return set(map(tuple, m.grid.index_to_cell(rows, cols).tolist()))


def test_grid_growth_keeps_cells_and_data() -> None:
    g = GrowingGrid({"a": (np.int16, -1)}, 0.05, margin_m=0.5)
    g.ensure((0, 0), (3, 3))
    rows, cols = g.cell_to_index(np.array([2, 3]))
    g.layers["a"][rows, cols] = 7
    g.ensure((-50, -20), (100, 5))
    rows, cols = g.cell_to_index(np.array([2, 3]))
    assert g.layers["a"][rows, cols] == 7
    assert int((g.layers["a"] == 7).sum()) == 1
    assert g.inside(np.array([[-50, -20], [100, 5]])).all()
    assert (g.layers["a"] == -1).sum() == g.layers["a"].size - 1
    np.testing.assert_allclose(g.cell_to_world([[2, 3]]), [[0.125, 0.175]])
    np.testing.assert_array_equal(g.world_to_cell([[0.125, 0.175], [-0.01, 0.0]]),
                                  [[2, 3], [-1, 0]])
    ox, oy = g.origin
    assert ox == pytest.approx(g.offset[0] * 0.05) and oy == pytest.approx(g.offset[1] * 0.05)


def test_grid_growth_is_bounded_and_a_refused_write_changes_nothing() -> None:
    g = GrowingGrid({"a": (np.int16, -1)}, 0.1, margin_m=5.0, max_side_m=10.0)  # 100 cells
    g.ensure((0, 0), (59, 9))
    # The margin is clipped to the bound, split evenly around the cells written.
    assert g.shape[1] == 100 and g.offset[0] == -20
    g.ensure((-20, 0), (79, 9))  # inside the storage
    shape, offset = g.shape, g.offset
    with pytest.raises(GridLimitError, match="more than max 10 m"):
        g.ensure((80, 0), (80, 0))  # 101 cells with what is stored
    with pytest.raises(GridLimitError):
        g.ensure_points(np.array([[1.0e5, 0.0]]))
    assert g.shape == shape and g.offset == offset


def test_a_frame_far_away_is_refused_and_the_map_kept() -> None:
    m = ObstacleMap(ObstacleMapConfig(max_extent=40.0))
    look_around(m.integrate, ROOM, K, [(0.0, 0.0)], n_yaw=2)
    before = {k: v.copy() for k, v in m.grid.layers.items()}
    far = camera_pose_matrix(1.0e5, 0.0, 0.0, 0.88, 0.0)
    depth = np.full((K.height, K.width), 2.0, dtype=np.float32)
    with pytest.raises(GridLimitError):
        m.integrate(depth, K, far)
    assert m.grid.nbytes == sum(v.nbytes for v in before.values())
    for k, v in m.grid.layers.items():
        np.testing.assert_array_equal(v, before[k])


def test_box_room_walls_match_truth(room_map: ObstacleMap) -> None:
    m = room_map
    truth = {c for c in wall_cells(ROOM, 0.05)
             if m.grid.inside(np.array(c)) and m.explored[m.grid.cell_to_index(np.array(c))]}
    pred = _cells(m, m.obstacle)
    iou = len(pred & truth) / len(pred | truth)
    assert iou >= 0.9
    assert len(truth) > 0.9 * len(wall_cells(ROOM, 0.05))  # nearly all walls were seen


def test_room_interior_explored_and_free(room_map: ObstacleMap) -> None:
    m = room_map
    xs = np.arange(-1.6, 1.65, 0.05)
    xy = np.stack(np.meshgrid(xs, xs), axis=-1).reshape(-1, 2)
    rows, cols = m.world_to_index(xy)
    assert m.explored[rows, cols].all()
    assert not m.obstacle[rows, cols].any()
    assert m.navigable()[rows, cols].all()
    # Behind the walls (outside the room, away from the doorway) nothing was seen.
    rows, cols = m.world_to_index(np.array([[-2.5, 0.0], [0.0, 2.5], [0.0, -2.5]]))
    assert not m.explored[rows, cols].any()


def test_inflation_keeps_robot_radius_from_walls(room_map: ObstacleMap) -> None:
    m = room_map
    rows, cols = np.nonzero(m.navigable())
    xy = m.index_to_world(rows, cols)
    obs = m.index_to_world(*np.nonzero(m.obstacle))
    near = np.abs(xy[:, 0] - 0.0) < 1.5  # inside-room band along x
    d = np.min(np.hypot(xy[near, None, 0] - obs[None, :, 0],
                        xy[near, None, 1] - obs[None, :, 1]), axis=1)
    assert d.min() > 0.18


def test_no_return_counts_as_free_up_to_max_range() -> None:
    m = ObstacleMap()
    depth = np.full((K.height, K.width), np.inf, dtype=np.float32)
    t = camera_pose_matrix(0.0, 0.0, 0.0, 0.88, 0.0)
    m.integrate(depth, K, t)
    rows, cols = m.world_to_index(np.array([[1.0, 0.0], [4.9, 0.0], [3.0, 1.5]]))
    assert m.explored[rows, cols].all()
    rows, cols = m.world_to_index(np.array([[5.3, 0.0], [-1.0, 0.0], [0.5, 3.0]]))
    assert not m.explored[rows, cols].any()
    assert not m.obstacle.any()


def test_nan_and_nonpositive_depth_mark_nothing() -> None:
    m = ObstacleMap()
    depth = np.full((K.height, K.width), np.nan, dtype=np.float32)
    depth[:, : K.width // 2] = 0.0
    m.integrate(depth, K, camera_pose_matrix(0.0, 0.0, 0.0, 0.88, 0.0))
    assert not m.explored.any() and not m.obstacle.any()


@pytest.mark.parametrize(
    "depth, transform",
    [
        (np.ones((240, 321), np.float32), camera_pose_matrix(0, 0, 0, 0.88, 0)),
        (np.ones((240, 320), np.int32), camera_pose_matrix(0, 0, 0, 0.88, 0)),
        (np.ones((240, 320, 1), np.float32), camera_pose_matrix(0, 0, 0, 0.88, 0)),
        (np.ones((240, 320), np.float32), np.full((4, 4), np.nan)),
        (np.ones((240, 320), np.float32), np.eye(3)),
        (np.ones((240, 320), np.float32), 2.0 * np.eye(4)),
    ],
)
def test_bad_input_rejected_without_touching_state(
    depth: np.ndarray, transform: np.ndarray
) -> None:
    m = ObstacleMap()
    look_around(m.integrate, ROOM, K, [(0.0, 0.0)], n_yaw=2)
    before = {k: v.copy() for k, v in m.grid.layers.items()}
    version, offset = m.version, m.grid.offset
    with pytest.raises(ValueError):
        m.integrate(depth, K, transform)
    assert m.version == version and m.grid.offset == offset
    for k, v in m.grid.layers.items():
        np.testing.assert_array_equal(v, before[k])


def test_obstacles_persist_until_seen_free_by_many_rays() -> None:
    cfg = ObstacleMapConfig(clear_free_hits=20)
    m = ObstacleMap(cfg)
    t_look = camera_pose_matrix(-1.0, 0.01, 0.0, 0.88, 0.0)  # looking at (1, 0), 2 m ahead
    t_away = camera_pose_matrix(-1.0, 0.01, math.pi, 0.88, 0.0)
    m.mark_obstacle(np.array([[1.0, 0.0]]))

    def occupied() -> bool:  # indices are looked up afresh: the grid may grow
        return bool(m.obstacle[m.world_to_index(np.array([1.0, 0.0]))])

    m.integrate(render_depth(ROOM, K, t_away), K, t_away)
    assert occupied()  # not in view: stays
    m.integrate(render_depth(ROOM, K, t_look), K, t_look)
    assert occupied()  # a few floor returns are not enough
    frames = 1
    while occupied() and frames < 30:
        m.integrate(render_depth(ROOM, K, t_look), K, t_look)
        frames += 1
    assert not occupied()
    assert 3 <= frames <= 20
    # A real wall keeps its hits and never clears.
    wall = m.world_to_index(np.array([2.025, 1.0]))
    assert m.obstacle[wall]


def test_pillar_is_mapped_and_blocks_the_view_behind() -> None:
    pillar = [Wall(0.975, -0.2, 0.975, 0.2), Wall(0.975, 0.2, 1.375, 0.2),
              Wall(0.975, -0.2, 1.375, -0.2), Wall(1.375, -0.2, 1.375, 0.2)]
    m = ObstacleMap()
    t = camera_pose_matrix(-1.0, 0.01, 0.0, 0.88, 0.0)
    m.integrate(render_depth(ROOM + pillar, K, t), K, t)
    assert m.obstacle[m.world_to_index(np.array([0.98, 0.0]))]
    # Straight behind the pillar the floor is hidden; to the side it is explored.
    assert not m.explored[m.world_to_index(np.array([1.8, 0.0]))]
    assert m.explored[m.world_to_index(np.array([1.8, 1.0]))]


def test_memory_small_on_20m_world() -> None:
    world = box_room(-9.975, -9.975, 20.0, 1.0)
    m = ObstacleMap()
    look_around(m.integrate, world, K, [(x, y) for x in (-6.0, 0.0, 6.0)
                                        for y in (-6.0, 0.0, 6.0)], n_yaw=6)
    h, w = m.grid.shape
    assert h >= 400 and w >= 400
    assert m.grid.nbytes <= 4 * 1000 * 1000  # 4 bytes a cell, under 1000 x 1000 cells


def test_occupancy_export_and_pgm_yaml_round_trip(room_map: ObstacleMap, tmp_path: Path
                                                  ) -> None:
    occ = room_map.to_occupancy()
    assert set(np.unique(occ.data).tolist()) == {-1, 0, 100}
    np.testing.assert_array_equal(occ.data == 100, room_map.obstacle)
    np.testing.assert_array_equal(occ.data >= 0, room_map.explored)
    yaml_path = save_map(occ, tmp_path / "room.yaml")
    text = yaml_path.read_text()
    for key in ("image: room.pgm", "mode: trinary", "negate: 0", "occupied_thresh: 0.65",
                "free_thresh: 0.196", "resolution: 0.05"):
        assert key in text
    img = read_pgm(tmp_path / "room.pgm")
    assert img.shape == occ.data.shape
    assert set(np.unique(img).tolist()) == {0, 205, 254}
    np.testing.assert_array_equal(img[::-1] == 0, occ.data == 100)  # top row = max y
    back = load_map(yaml_path)
    np.testing.assert_array_equal(back.data, occ.data)
    assert back.origin == pytest.approx(occ.origin) and back.resolution == occ.resolution
    rebuilt = ObstacleMap.from_occupancy(back)
    probe = np.array([[0.0, 0.0], [2.025, 1.0], [-3.0, 0.0]])
    for layer in ("obstacle", "explored"):
        a = getattr(rebuilt, layer)[rebuilt.world_to_index(probe)]
        b = getattr(room_map, layer)[room_map.world_to_index(probe)]
        np.testing.assert_array_equal(a, b)
    assert int(rebuilt.obstacle.sum()) == int(room_map.obstacle.sum())


def test_load_map_applies_thresholds(tmp_path: Path) -> None:
    from oval_ros.mapping.map_io import write_pgm

    write_pgm(tmp_path / "m.pgm", np.array([[0, 100, 205, 254]], dtype=np.uint8))
    (tmp_path / "m.yaml").write_text(
        "image: m.pgm\nresolution: 0.1\norigin: [-1.0, 2.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.25\nmode: trinary\n"
    )
    occ = load_map(tmp_path / "m.yaml")
    # p = (255 - v) / 255: 1.0 occupied, 0.61 unknown; 0.196 (grey 205) is free under
    # free_thresh 0.25 (the pitfall the saver avoids by writing 0.196); 0.004 free.
    np.testing.assert_array_equal(occ.data, [[100, -1, 0, 0]])
    assert occ.origin == (-1.0, 2.0) and occ.resolution == 0.1
