"""Default, label-free instance association of MemoryStore on ray-cast frames (no ROS).

Every frame is rendered from a small scene of axis-aligned boxes (objects, walls) over a
floor plane, for the simulator's pinhole camera (320x240, f = 200 px, 0.88 m above the
floor, tilted down) at a robot pose: planar depth in metres (NaN past 10 m, a depth
camera's range), colours with per-face shading and a checker texture, and each object's
detection box from the pixels where it is the nearest surface (an occluded object is
not detected, a partly hidden one gets the box of what shows). The room's colour is the
colour of its walls and floor, so the scene histogram of a frame depends on the room.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pytest
from numpy.typing import NDArray

from oval_ros.detections import Detection
from oval_ros.geometry import CameraIntrinsics, camera_pose_matrix
from oval_ros.memory.entry import MemoryEntry
from oval_ros.memory.store import DetectionFate, Fate, MemoryStore

K = CameraIntrinsics(320, 240, 200.0, 200.0, 160.0, 120.0)
CAMERA_HEIGHT = 0.88  # MemoryConfig.camera_height: the store's floor is z = 0
TILT = -0.5  # rad, looking down: a floor object 1 m away is in view
MAX_RANGE = 10.0
MIN_PIXELS = 40  # fewer visible pixels: the detector does not see the object

Rgb = tuple[int, int, int]
Vec = tuple[float, float, float]


@dataclass(frozen=True)
class Solid:
    """An axis-aligned box; ``name`` non-empty for a detectable object; ``checker`` (m):
    texture cell size measured from ``lo`` (identical objects look identical)."""

    lo: Vec
    hi: Vec
    rgb: Rgb
    name: str = ""
    checker: float = 0.0


@dataclass(frozen=True)
class FloorZone:
    """Floor colour over x_min <= x < x_max (the first zone holding a point wins)."""

    x_min: float
    x_max: float
    rgb: Rgb


@dataclass(frozen=True)
class Scene:
    solids: tuple[Solid, ...]
    floor: tuple[FloorZone, ...]


@dataclass(frozen=True)
class View:
    rgb: NDArray[np.uint8]
    depth: NDArray[np.float32]
    pose: NDArray[np.float64]
    boxes: dict[str, tuple[int, int, int, int]]


def cube(centre: tuple[float, float], size: Vec, rgb: Rgb, name: str,
         checker: float = 0.0) -> Solid:
    """A box standing on the floor, centred at (x, y)."""
    x, y = centre
    return Solid((x - size[0] / 2, y - size[1] / 2, 0.0),
                 (x + size[0] / 2, y + size[1] / 2, size[2]), rgb, name, checker)


def room_walls(x_min: float, x_max: float, y_min: float, y_max: float, rgb: Rgb,
               height: float = 2.5, t: float = 0.1) -> tuple[Solid, ...]:
    """The four walls enclosing a rectangle (inner faces on its sides)."""
    return (
        Solid((x_min - t, y_min - t, 0.0), (x_min, y_max + t, height), rgb),
        Solid((x_max, y_min - t, 0.0), (x_max + t, y_max + t, height), rgb),
        Solid((x_min, y_min - t, 0.0), (x_max, y_min, height), rgb),
        Solid((x_min, y_max, 0.0), (x_max, y_max + t, height), rgb),
    )


def shade(rgb: Rgb, factor: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.clip(np.asarray(rgb, np.float64)[None, :] * factor[:, None], 0.0, 255.0)


def render(scene: Scene, x: float, y: float, yaw: float, tilt: float = TILT) -> View:
    """Ray-cast the scene for a camera at robot pose (x, y, yaw)."""
    pose = camera_pose_matrix(x, y, yaw, CAMERA_HEIGHT, tilt)
    cols, rows = np.meshgrid(np.arange(K.width, dtype=np.float64),
                             np.arange(K.height, dtype=np.float64))
    d_opt = np.stack([(cols - K.cx) / K.fx, (rows - K.cy) / K.fy, np.ones_like(cols)], -1)
    dirs = d_opt.reshape(-1, 3) @ pose[:3, :3].T  # ray parameter = planar depth
    origin = pose[:3, 3]
    n = dirs.shape[0]
    best = np.full(n, np.inf)
    hit = np.full(n, -1)  # solid index; -2 floor; -1 nothing
    axis = np.zeros(n, np.int64)
    inv = 1.0 / np.where(np.abs(dirs) < 1e-12, 1e-12, dirs)
    inv_axes = [np.ascontiguousarray(inv[:, i]) for i in range(3)]
    for k, s in enumerate(scene.solids):
        near_axes, t_out = [], best.copy()  # the slab method, one axis at a time
        for i in range(3):
            t1 = (s.lo[i] - origin[i]) * inv_axes[i]
            t2 = (s.hi[i] - origin[i]) * inv_axes[i]
            near_axes.append(np.minimum(t1, t2))
            np.minimum(t_out, np.maximum(t1, t2), out=t_out)
        t_in = np.maximum(np.maximum(near_axes[0], near_axes[1]), near_axes[2])
        ok = (t_in <= t_out) & (t_in > 1e-6) & (t_in < best)
        best[ok] = t_in[ok]
        hit[ok] = k
        axis[ok] = np.argmax(np.stack([a[ok] for a in near_axes], axis=1), axis=1)
    down = dirs[:, 2] < -1e-12
    t_floor = np.where(down, -origin[2] / np.where(down, dirs[:, 2], -1.0), np.inf)
    ok = down & (t_floor > 1e-6) & (t_floor < best)
    best[ok] = t_floor[ok]
    hit[ok] = -2
    points = origin + dirs * np.where(np.isfinite(best), best, 0.0)[:, None]
    rgb = np.zeros((n, 3))
    rgb[:] = (20, 20, 20)  # beyond the walls: never reached indoors
    for k, s in enumerate(scene.solids):
        m = hit == k
        if not m.any():
            continue
        factor = np.array([0.8, 0.65, 1.0])[axis[m]]
        if s.checker > 0.0:
            cells = np.floor((points[m] - np.asarray(s.lo)) / s.checker + 1e-9).sum(axis=1)
            factor = factor * np.where(cells % 2 == 0, 1.0, 0.55)
        rgb[m] = shade(s.rgb, factor)
    m = hit == -2
    fx, fy = points[m, 0], points[m, 1]
    tiles = np.where((np.floor(fx / 0.5) + np.floor(fy / 0.5)) % 2 == 0, 1.0, 0.85)
    colour = np.zeros((int(m.sum()), 3))
    for zone in reversed(scene.floor):
        inside = (fx >= zone.x_min) & (fx < zone.x_max)
        colour[inside] = zone.rgb
    rgb[m] = colour * tiles[:, None]
    depth = np.where(np.isfinite(best) & (best <= MAX_RANGE), best, np.nan)
    boxes: dict[str, tuple[int, int, int, int]] = {}
    hit_img = hit.reshape(K.height, K.width)
    for k, s in enumerate(scene.solids):
        if not s.name:
            continue
        r, c = np.nonzero(hit_img == k)
        if r.size >= MIN_PIXELS:
            boxes[s.name] = (int(c.min()), int(r.min()), int(c.max()) + 1, int(r.max()) + 1)
    return View(rgb.reshape(K.height, K.width, 3).astype(np.uint8),
                depth.reshape(K.height, K.width).astype(np.float32), pose, boxes)


Pose = tuple[float, float, float, float]  # robot x, y, yaw; camera tilt


def facing(target: tuple[float, float], heading: float, radius: float, tilt: float = TILT
           ) -> Pose:
    """Robot pose on a circle of ``radius`` around ``target`` at bearing ``heading``
    (from the target), facing the target."""
    x = target[0] + radius * math.cos(heading)
    y = target[1] + radius * math.sin(heading)
    return x, y, math.atan2(target[1] - y, target[0] - x), tilt


def observe(store: MemoryStore, view: View, labels: dict[str, str], stamp: float,
            score: float = 0.8) -> dict[str, DetectionFate]:
    """Insert the detections of the named objects visible in ``view``."""
    names = [n for n in labels if n in view.boxes]
    outs = store.insert_detections(view.rgb, view.depth, K, view.pose,
                                   [Detection(labels[n], score, view.boxes[n]) for n in names],
                                   stamp)
    return dict(zip(names, outs, strict=True))


def describe(entries: Sequence[MemoryEntry]) -> str:
    return "; ".join(
        f"#{e.id} {e.label} X=({e.position[0]:.2f}, {e.position[1]:.2f}, "
        f"{e.position[2]:.2f}) extent {e.extent:.2f} obs {e.observations}" for e in entries)


def room(rgb: Rgb, floor: Rgb, *objects: Solid, half: float = 6.0) -> Scene:
    return Scene((*room_walls(-half, half, -half, half, rgb), *objects),
                 (FloorZone(-math.inf, math.inf, floor),))


BLUE_ROOM, BLUE_FLOOR = (70, 110, 170), (150, 120, 90)
GREEN_ROOM, GREEN_FLOOR = (90, 160, 80), (200, 200, 190)
HEADINGS = [2.0 * math.pi * k / 12 for k in range(12)]


# --- a. one object from 12 headings at 3 distances ------------------------------------

SOFA_SPLITS = pytest.mark.xfail(strict=True, reason=(
    "known limitation (README): one view's X lies on the side it sees, so views of a 2 m "
    "sofa from its ends and sides lie up to 2 m apart against a gate of ~0.9 m, and X seen "
    "through the sofa's own near face counts as occluded: 2 entries"))
WALL_8CM_SAME_COLOURS = pytest.mark.xfail(strict=True, reason=(
    "known limitation (README): behind an 8 cm wall the other cup's X is only 0.166 m "
    "deeper than the wall face, under the occlusion margin (0.175 m), and the scene "
    "histograms agree: 1 entry"))


@pytest.mark.parametrize(("size", "label", "margin"), [
    ((0.5, 0.5, 0.5), "box", 0.0),
    pytest.param((2.0, 0.9, 0.8), "sofa", 1.0, marks=SOFA_SPLITS),
], ids=["box_0.5m", "sofa_2m"])
def test_one_object_from_36_views_is_one_entry(size: Vec, label: str, margin: float) -> None:
    # The robot stands 1, 2 and 3 m from the object's centre (the sofa: from its 1 m
    # bounding circle, so that it never stands inside it), facing it.
    scene = room(BLUE_ROOM, BLUE_FLOOR, cube((0.0, 0.0), size, (180, 60, 50), "obj", 0.1))
    store = MemoryStore()
    seen = 0
    for distance in (1.0, 2.0, 3.0):
        for heading in HEADINGS:
            view = render(scene, *facing((0.0, 0.0), heading, distance + margin))
            assert "obj" in view.boxes
            out = observe(store, view, {"obj": label}, float(seen))["obj"]
            assert out.fate is not Fate.DROPPED, out.reason
            seen += 1
    entries = store.entries()
    assert len(entries) == 1, describe(entries)
    assert entries[0].observations == 36
    np.testing.assert_allclose(entries[0].position[:2], [0.0, 0.0], atol=0.15)


# --- b. two identical chairs 1 m apart ----------------------------------------------

def test_two_identical_chairs_one_metre_apart_are_two_entries() -> None:
    chairs = {"a": (0.0, -0.5), "b": (0.0, 0.5)}
    scene = room(BLUE_ROOM, BLUE_FLOOR, *(
        cube(c, (0.5, 0.5, 0.5), (160, 90, 40), name, 0.1) for name, c in chairs.items()))
    store = MemoryStore()
    labels = {"a": "chair", "b": "chair"}
    poses = [
        # together, from the front, from behind and obliquely
        (-2.0, 0.0, 0.0, TILT), (-3.0, 0.0, 0.0, TILT), (2.5, 0.0, math.pi, TILT),
        (-2.0, -1.0, 0.4, TILT), facing(chairs["a"], -2.3, 1.2),
        facing(chairs["b"], 2.3, 1.2),
        # from either end, close and looking down: the far chair is hidden or above the
        # image, the near one's box touches the top border (a truncated view)
        *(facing(chairs[n], b, r, -0.9) for n, b in (("a", -math.pi / 2),
                                                     ("b", math.pi / 2))
          for r in (0.8, 1.0, 1.2)),
    ]
    together = apart = 0
    for k, p in enumerate(poses):
        view = render(scene, *p)
        outs = observe(store, view, labels, float(k))
        assert list(outs) in (["a", "b"], ["a"], ["b"]), (p, view.boxes)
        together += len(outs) == 2
        apart += len(outs) == 1
        assert all(o.fate is not Fate.DROPPED for o in outs.values())
    assert (together, apart) == (6, 6)
    entries = store.entries()
    assert len(entries) == 2, describe(entries)
    assert sum(e.observations for e in entries) == together * 2 + apart
    for e in entries:
        assert min(math.dist(e.position[:2], c) for c in chairs.values()) < 0.2, describe(
            entries)


# --- c. two cups on either side of a thin wall ----------------------------------------

def two_rooms(wall: float, rgb_a: Rgb, rgb_b: Rgb, floor_a: Rgb, floor_b: Rgb) -> Scene:
    """Room A x < 0, room B x > 0 (x in [-4, 4], y in [-3, 3]), one ``wall`` m thick
    wall between them with each face in its room's colour, and a 0.1 m cup standing
    against the wall on either side (centres at x = ±(wall/2 + 0.05))."""
    t, h, w = 0.1, 2.5, wall / 2.0
    cup_x = w + 0.05
    solids = (
        Solid((-4.0 - t, -3.0 - t, 0.0), (-4.0, 3.0 + t, h), rgb_a),
        Solid((-4.0, -3.0 - t, 0.0), (0.0, -3.0, h), rgb_a),
        Solid((-4.0, 3.0, 0.0), (0.0, 3.0 + t, h), rgb_a),
        Solid((-w, -3.0, 0.0), (0.0, 3.0, h), rgb_a),
        Solid((0.0, -3.0, 0.0), (w, 3.0, h), rgb_b),
        Solid((0.0, -3.0 - t, 0.0), (4.0, -3.0, h), rgb_b),
        Solid((0.0, 3.0, 0.0), (4.0, 3.0 + t, h), rgb_b),
        Solid((4.0, -3.0 - t, 0.0), (4.0 + t, 3.0 + t, h), rgb_b),
        cube((-cup_x, 0.0), (0.1, 0.1, 0.1), (235, 235, 225), "cup_a", 0.025),
        cube((cup_x, 0.0), (0.1, 0.1, 0.1), (235, 235, 225), "cup_b", 0.025),
    )
    return Scene(solids, (FloorZone(-math.inf, 0.0, floor_a), FloorZone(0.0, math.inf,
                                                                          floor_b)))


def cup_views(cup_x: float) -> list[Pose]:
    """Views of the cup at x = ``cup_x`` from its own room (facing the wall)."""
    base = 0.0 if cup_x > 0 else math.pi
    return [facing((cup_x, 0.0), base + a, r) for r in (1.0, 1.5, 2.0)
            for a in (-0.8, -0.4, 0.0, 0.4, 0.8)]


@pytest.mark.parametrize(("wall", "same_colours"), [
    (0.10, False), (0.10, True), (0.08, False),
    pytest.param(0.08, True, marks=WALL_8CM_SAME_COLOURS),
], ids=["wall_10cm-room_colours", "wall_10cm-same_colours", "wall_8cm-room_colours",
        "wall_8cm-same_colours"])
def test_cups_either_side_of_a_wall_are_two_entries(wall: float, same_colours: bool
                                                    ) -> None:
    # The cups' centres are wall + 0.1 m apart: about one cup's association gate
    # (0.15 + 0.5 · ~0.15 m extent ≈ 0.225 m), well inside its band. With the same colours
    # on both sides only the occlusion test (the wall in front of the other cup's X)
    # tells them apart: without it (occlusion_margin 100 m) the 10 cm case merges them.
    if same_colours:
        scene = two_rooms(wall, BLUE_ROOM, BLUE_ROOM, BLUE_FLOOR, BLUE_FLOOR)
    else:
        scene = two_rooms(wall, BLUE_ROOM, GREEN_ROOM, BLUE_FLOOR, GREEN_FLOOR)
    store = MemoryStore()
    labels = {"cup_a": "cup", "cup_b": "cup"}
    stamp = 0.0
    # Alternate the rooms, as a robot walking through the door and back would.
    cup_x = wall / 2.0 + 0.05
    for pa, pb in zip(cup_views(-cup_x), cup_views(cup_x), strict=True):
        for p, name in ((pa, "cup_a"), (pb, "cup_b")):
            view = render(scene, *p)
            assert set(view.boxes) == {name}, (p, view.boxes)
            out = observe(store, view, labels, stamp)[name]
            assert out.fate is not Fate.DROPPED, out.reason
            stamp += 1.0
    entries = store.entries()
    assert len(entries) == 2, describe(entries)
    assert [e.observations for e in entries] == [15, 15]
    xs = sorted(float(e.position[0]) for e in entries)
    assert xs[0] < -wall / 2.0 < wall / 2.0 < xs[1], describe(entries)


# --- d. one cup under four names --------------------------------------------------------

def test_one_cup_under_four_names_is_one_entry_found_by_cup_and_mug() -> None:
    scene = room(BLUE_ROOM, BLUE_FLOOR,
                 cube((0.0, 0.0), (0.1, 0.1, 0.12), (235, 235, 225), "cup", 0.025))
    store = MemoryStore()
    names = ["cup", "mug", "tea cup", "white cup"]
    for k in range(12):
        view = render(scene, *facing((0.0, 0.0), HEADINGS[k], 1.0 + 0.25 * (k % 3)))
        out = observe(store, view, {"cup": names[k % 4]}, float(k))["cup"]
        assert out.fate is not Fate.DROPPED, out.reason
    entries = store.entries()
    assert len(entries) == 1, describe(entries)
    [e] = entries
    assert set(e.labels) == set(names)
    assert all(w > 0.0 for w in e.labels.values())
    assert [r.id for r in store.query("cup", ["mug"]).entries] == [e.id]


# --- e. a 5 % label confusion stream ------------------------------------------------

PLANT = cube((0.0, 0.0), (0.3, 0.3, 0.5), (60, 140, 60), "plant", 0.05)


def plant_pose(k: int) -> Pose:
    return facing((0.0, 0.0), 2.0 * math.pi * k / 25, 1.2 + 0.4 * (k % 4))


def test_five_percent_confusion_keeps_one_entry_with_the_right_top_label() -> None:
    scene = room(BLUE_ROOM, BLUE_FLOOR, PLANT)
    store = MemoryStore()
    rng = np.random.default_rng(2)
    wrong = 0
    for k in range(100):
        confused = bool(rng.random() < 0.05)
        wrong += confused
        score = float(rng.uniform(0.5, 0.95))
        view = render(scene, *plant_pose(k))
        label = "vase" if confused else "potted plant"
        out = observe(store, view, {"plant": label}, float(k), score)["plant"]
        assert out.fate is not Fate.DROPPED, out.reason
    assert wrong == 5  # this seed's stream: five confusions in 100
    entries = store.entries()
    assert len(entries) == 1, describe(entries)
    [e] = entries
    assert e.observations == 100
    assert e.label == "potted plant"
    assert e.labels.get("vase", 0.0) / sum(e.labels.values()) < 0.2



def test_synonymous_wordings_outweigh_a_stronger_single_wrong_label() -> None:
    # A sofa called "sofa", "brown sofa", "couch" (together 60 %) and "coffee table" (the
    # table in front of it, 40 %): no single wording outweighs "coffee table", their
    # concept does, so S_i names the sofa.
    scene = room(BLUE_ROOM, BLUE_FLOOR, PLANT)
    store = MemoryStore()
    stream = ["coffee table", "sofa", "brown sofa", "couch", "coffee table"] * 4
    for k, label in enumerate(stream):
        observe(store, render(scene, *plant_pose(k)), {"plant": label}, float(k), 0.8)
    [e] = store.entries()
    assert max(e.labels, key=lambda k: e.labels[k]) == "coffee table"
    assert e.label in ("sofa", "brown sofa", "couch")  # its heaviest sofa wording


# --- f. rejection -------------------------------------------------------------------

def test_rejection_drops_the_goal_evidence_and_new_views_add_it_back() -> None:
    scene = room(BLUE_ROOM, BLUE_FLOOR, PLANT)
    store = MemoryStore()
    stream = ["potted plant", "vase", "potted plant", "potted plant", "vase",
              "potted plant", "potted plant", "potted plant"]
    for k, label in enumerate(stream):
        observe(store, render(scene, *plant_pose(k)), {"plant": label}, float(k))
    [e] = store.entries()
    assert e.labels["vase"] > 0.0 and e.rejections == 0
    assert store.reject(e.id, "vase") == ["vase"]
    [after] = store.entries()
    assert after.id == e.id and "vase" not in after.labels and after.rejections == 1
    assert after.label == "potted plant"
    assert store.query("vase").entries == []
    for k in range(3):
        out = observe(store, render(scene, *plant_pose(10 + k)), {"plant": "vase"},
                      10.0 + k)["plant"]
        assert (out.fate, out.entry_id) == (Fate.MERGED, e.id)
    [again] = store.entries()
    assert again.labels["vase"] > 0.0 and again.rejections == 1
    assert again.observations == len(stream) + 3
    assert again.label == "potted plant"
