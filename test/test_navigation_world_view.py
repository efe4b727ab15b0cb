"""The in-process world view, and the occupancy round trip the ROS mirror relies on."""

from __future__ import annotations

import math

import numpy as np

from oval_ros.actions import Action
from oval_ros.detections import Detection
from oval_ros.geometry import CameraIntrinsics, camera_pose_matrix
from oval_ros.mapping.frontiers import FrontierConfig
from oval_ros.mapping.obstacle_map import ObstacleMap, ObstacleMapConfig
from oval_ros.mapping.planner import plan_path
from oval_ros.memory.store import MemoryStore
from oval_ros.navigation.world_view import InProcessWorldView, MirrorWorldView, frontiers_of
from sim_bridge.simulator import SimConfig, Simulator
from sim_bridge.world_generator import small_world


def kitchen_map() -> ObstacleMap:
    omap = ObstacleMap(ObstacleMapConfig())
    with Simulator(small_world(), SimConfig(width=160, height=120)) as sim:
        sim.reset(1.0, 1.0, 0.0)
        for _ in range(12):
            obs = sim.observe()
            omap.integrate(obs.depth, obs.intrinsics, obs.T_map_optical)
            sim.step(Action.TURN_LEFT)
    return omap


def test_frontiers_and_paths_survive_the_occupancy_round_trip() -> None:
    live = kitchen_map()
    mirror = ObstacleMap.from_occupancy(live.to_occupancy(), live.config)
    cfg = FrontierConfig()
    a, b = frontiers_of(live, (1.0, 1.0), cfg), frontiers_of(mirror, (1.0, 1.0), cfg)
    assert len(a) >= 1
    # Same frontiers; positions agree to rounding (the mirror's cell origin is the export's
    # origin, so cell centres are computed from another base).
    assert [f.size for f in a] == [f.size for f in b]
    np.testing.assert_allclose([f.position for f in a], [f.position for f in b], atol=1e-9)
    pa = plan_path(live, (1.0, 1.0), a[0].position)
    pb = plan_path(mirror, (1.0, 1.0), a[0].position)
    assert pa is not None and pb is not None
    np.testing.assert_allclose(pa.points, pb.points, atol=1e-9)


def test_candidates_use_the_word_boundary_query_and_rejection() -> None:
    memory = MemoryStore()
    k = CameraIntrinsics.from_hfov(160, 120, math.radians(79.0))
    depth = np.full((120, 160), 2.0, np.float32)
    rgb = np.zeros((120, 160, 3), np.uint8)
    t = camera_pose_matrix(0.0, 0.0, 0.0, 0.88, 0.0)
    dets = [Detection("red mug", 0.9, (70, 50, 90, 70)),
            Detection("cupboard", 0.9, (0, 0, 40, 40))]
    memory.insert_detections(rgb, depth, k, t, dets, 0.0)
    view = InProcessWorldView(ObstacleMap(), memory)
    found = view.candidates(["cup", "mug"])
    assert [c.label for c in found] == ["red mug"]
    assert abs(found[0].position[0] - 2.0) < 0.05 and abs(found[0].position[1]) < 0.05
    assert 0.0 < found[0].confidence <= 1.0
    assert sorted(label for _, label in view.remembered_objects()) == ["cupboard", "red mug"]
    assert found[0].share == 1.0
    # "This entry is not a cup": its cup/mug evidence goes, the object stays remembered.
    assert view.reject_entry(found[0].id, ["cup", "mug"])
    assert not view.reject_entry(999, ["cup"])
    assert view.candidates(["cup", "mug"]) == []
    rejected = memory.get(found[0].id)
    assert rejected is not None and rejected.labels == {} and rejected.rejections == 1


def test_the_mirror_follows_changes_as_it_follows_snapshots() -> None:
    memory = MemoryStore()
    k = CameraIntrinsics.from_hfov(160, 120, math.radians(79.0))
    rgb = np.zeros((120, 160, 3), np.uint8)
    depth = np.full((120, 160), 2.0, np.float32)

    def see(x: float, dets: list[Detection]) -> None:
        memory.insert_detections(rgb, depth, k, camera_pose_matrix(x, 0.0, 0.0, 0.88, 0.0),
                                 dets, x)

    by_changes = MirrorWorldView(ObstacleMapConfig())
    by_snapshots = MirrorWorldView(ObstacleMapConfig())
    memory.take_changes()
    see(0.0, [Detection("red mug", 0.9, (70, 50, 90, 70)),
              Detection("chair", 0.9, (0, 0, 40, 40))])
    see(0.0, [Detection("cup", 0.9, (70, 50, 90, 70))])  # merges into the mug
    see(4.0, [Detection("cup", 0.9, (70, 50, 90, 70))])  # another cup
    for step in range(3):
        if step == 1:
            memory.remove(2)
        if step == 2:
            memory.reject(1, "cup", ["mug"])
        changes = memory.take_changes()
        by_changes.update_entries(changes.changed, changes.removed)
        by_snapshots.set_entries(memory.entries())

        def seen(view: MirrorWorldView) -> list[tuple[int, str, float]]:
            return [(c.id, c.label, c.share) for c in view.candidates(["cup", "mug"])]
        assert seen(by_changes) == seen(by_snapshots)
        assert sorted(by_changes.remembered_objects()) == sorted(
            by_snapshots.remembered_objects())
    assert [c.id for c in by_changes.candidates(["cup", "mug"])] == [3]
