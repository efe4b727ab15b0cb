"""Process level: crafted map/save, map/load, memory/save and memory/load requests are
refused by the installed nodes, which stay up and still serve a valid round trip."""

from __future__ import annotations

import os
import sqlite3
from pathlib import Path

import numpy as np
from conftest import Probe, Processes, executable
from nav_msgs.msg import OccupancyGrid
from oval_interfaces.msg import MemoryEntryArray
from oval_interfaces.srv import MapFile, MemoryStore

from oval_ros import qos
from oval_ros.mapping.map_io import encode_pgm
from oval_ros.memory.entry import MemoryEntry
from oval_ros.memory.persistence import MemoryDB

GOOD = ("image: good.pgm\nresolution: 0.05\norigin: [-1.0, 2.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n")


def crafted_maps(maps: Path, outside: Path) -> dict[str, str]:
    """Crafted map files in the map folder: request name -> expected reason."""
    (outside / "secret.pgm").write_bytes(encode_pgm(np.zeros((2, 2), np.uint8)))
    (maps / "good.pgm").write_bytes(encode_pgm(np.array([[0, 254, 205]], np.uint8)))
    yamls = {
        "syntax": ("image: [good.pgm\n", "not valid YAML"),
        "origin1": (GOOD.replace("[-1.0, 2.0, 0.0]", "[1]"), "'origin' must be a list"),
        "image5": (GOOD.replace("image: good.pgm", "image: 5"), "'image' must be a file"),
        "zero": (GOOD.replace("image: good.pgm", "image: /dev/zero"), "outside the map"),
        "tiny": (GOOD.replace("0.05", "1e-9"), "'resolution' 1e-09 m is outside"),
        "escape": (GOOD.replace("good.pgm", "../outside/secret.pgm"), "outside the map"),
        "huge": (GOOD.replace("good.pgm", "huge.pgm"), "each side must be 1..4096"),
        "fifo": (GOOD.replace("good.pgm", "fifo.pgm"), "not a regular file"),
        "link": (GOOD.replace("good.pgm", "link.pgm"), "outside the map"),
        "notimage": (GOOD.replace("good.pgm", "syntax.yaml"), "neither a binary PGM"),
    }
    for name, (text, _) in yamls.items():
        (maps / f"{name}.yaml").write_text(text)
    (maps / "huge.pgm").write_bytes(b"P5\n200000 200000\n255\n\x00")
    os.mkfifo(maps / "fifo.pgm")
    (maps / "link.pgm").symlink_to(outside / "secret.pgm")
    os.mkfifo(maps / "pipe.yaml")
    reasons = {name: reason for name, (_, reason) in yamls.items()}
    reasons.update({"pipe": "not a regular file", "../outside/secret": "outside the map",
                    str(outside / "secret"): "outside the map", "/": "names a folder",
                    ".": "names a folder", "": "empty file name",
                    "x" * 5000: "longer than 1024", "missing": "no file 'missing.yaml'"})
    return reasons


def test_crafted_map_requests_leave_the_mapping_node_serving(
    processes: Processes, probe: Probe, tmp_path: Path
) -> None:
    maps, outside = tmp_path / "maps", tmp_path / "outside"
    maps.mkdir()
    outside.mkdir()
    reasons = crafted_maps(maps, outside)
    proc = processes.start([executable("mapping"), "--ros-args", "-p", f"map_dir:={maps}"],
                           "mapping")
    grids: list[OccupancyGrid] = []
    probe.node.create_subscription(OccupancyGrid, "map", grids.append, qos.LATCHED)
    save = probe.node.create_client(MapFile, "map/save")
    load = probe.node.create_client(MapFile, "map/load")

    for name, reason in reasons.items():
        answer = probe.call(load, MapFile.Request(path=name))
        assert not answer.success and reason in answer.message, (name, answer.message)
        assert str(tmp_path) not in answer.message.replace(name, "")
        assert proc.poll() is None, processes.log_text("mapping")
    # The same answer whether a file outside exists or not.
    there = probe.call(load, MapFile.Request(path=str(outside / "secret"))).message
    absent = probe.call(load, MapFile.Request(path=str(outside / "absent"))).message
    assert there.replace("secret", "?") == absent.replace("absent", "?")
    assert not grids, "no refused load may publish a map"

    # A valid map loads; saving it is refused outside the folder and over existing files.
    (maps / "good.yaml").write_text(GOOD)
    loaded = probe.call(load, MapFile.Request(path="good"))
    assert loaded.success, loaded.message
    assert probe.wait(lambda: bool(grids), 30)
    for name, reason in (("/", "names a folder"), (".", "names a folder"),
                         ("..", "names a folder"), ("../outside/new", "outside the map"),
                         (str(outside / "new"), "outside the map"), ("", "empty file name"),
                         ("good", "exists; set overwrite"), ("sub/", "names a folder")):
        answer = probe.call(save, MapFile.Request(path=name))
        assert not answer.success and reason in answer.message, (name, answer.message)
    assert sorted(p.name for p in outside.iterdir()) == ["secret.pgm"]
    assert (maps / "good.yaml").read_text() == GOOD
    assert proc.poll() is None
    assert "dropped input (map_load): cannot load: map 'syntax'" in processes.log_text(
        "mapping")

    # The round trip still works: save under a new name (and again with overwrite), load.
    saved = probe.call(save, MapFile.Request(path="floors/copy"), resend=None)
    assert saved.success and "'floors/copy.yaml'" in saved.message, saved.message
    again = probe.call(save, MapFile.Request(path="floors/copy", overwrite=True))
    assert again.success, again.message
    n = len(grids)
    assert probe.call(load, MapFile.Request(path=str(maps / "floors" / "copy.yaml"))).success
    assert probe.wait(lambda: len(grids) > n, 30)
    grid = grids[-1]
    assert grid.info.resolution == np.float32(0.05)
    cells = np.asarray(grid.data, dtype=np.int8).reshape(grid.info.height, grid.info.width)
    # The loaded 1 x 3 map (occupied, free, unknown from x = -1 m at y = 2 m) is in the copy,
    # inside the unknown margin the grid keeps around it.
    col = round((-1.0 - grid.info.origin.position.x) / 0.05)
    row = round((2.0 - grid.info.origin.position.y) / 0.05)
    assert cells[row, col: col + 3].tolist() == [100, 0, -1]
    assert (cells == 100).sum() == 1 and (cells == 0).sum() == 1
    assert proc.poll() is None


def memory_db(path: Path) -> None:
    """Scene 'good' with one entry; scene 'broken' with one whose stored row is damaged."""
    db = MemoryDB(path)
    hist = np.full((8, 8, 4), 1.0 / 256, np.float32)
    for eid, key in ((1, "good"), (2, "broken")):
        db.insert(MemoryEntry(id=eid, label="cup", position=np.array([1.0, 2.0, 0.5]),
                              histogram=hist, confidence=0.5, scene_key=key,
                              labels={"cup": 1.0}, views=[hist]))
    db.close()
    with sqlite3.connect(path) as conn:
        conn.execute("UPDATE entries SET hist_shape='eight,8' WHERE id=2")


def test_crafted_memory_requests_leave_the_memory_node_serving(
    processes: Processes, probe: Probe, tmp_path: Path
) -> None:
    db = tmp_path / "memory.sqlite"
    memory_db(db)
    proc = processes.start([executable("memory"), "--ros-args", "-p", f"db_path:={db}",
                            "-p", "scene_key:=good"], "memory")
    entries: list[MemoryEntryArray] = []
    probe.node.create_subscription(MemoryEntryArray, "memory/entries", entries.append,
                                   qos.LATCHED)
    save = probe.node.create_client(MemoryStore, "memory/save")
    load = probe.node.create_client(MemoryStore, "memory/load")
    assert probe.wait(lambda: bool(entries) and len(entries[-1].entries) == 1, 60)

    for client in (save, load):
        for key, reason in (("k" * 100_000, "longer than 256"),
                            ("a\nb", "control characters")):
            answer = probe.call(client, MemoryStore.Request(scene_key=key))
            assert not answer.success and reason in answer.message, answer.message
    broken = probe.call(load, MemoryStore.Request(scene_key="broken"))
    assert not broken.success and "scene 'broken' is unreadable" in broken.message
    # The current scene came back, and the node still serves.
    assert broken.entry_count == 1
    assert probe.wait(lambda: [e.scene_key for e in entries[-1].entries] == ["good"], 30)
    assert proc.poll() is None, processes.log_text("memory")
    assert "dropped input (memory_save)" in processes.log_text("memory")  # the first

    saved = probe.call(save, MemoryStore.Request(scene_key=""))
    assert saved.success and saved.entry_count == 1, saved.message
    other = probe.call(load, MemoryStore.Request(scene_key="fresh"))
    assert other.success and other.entry_count == 0
    back = probe.call(load, MemoryStore.Request(scene_key="good"))
    assert back.success and back.entry_count == 1, back.message
    assert proc.poll() is None
