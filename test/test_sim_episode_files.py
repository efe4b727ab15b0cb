"""Episode files as sim/reset gets them: anything but a dataset is a ValueError (the node
answers "reset refused"), never another exception; recent worlds come from a cache."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

import sim_bridge.episodes as episodes
from sim_bridge.episodes import Dataset, load_dataset, save_dataset
from sim_bridge.session import SimSession
from sim_bridge.simulator import SimConfig
from sim_bridge.world_generator import generate_world


@pytest.fixture(scope="module")
def valid() -> dict[str, Any]:
    world = generate_world(0)
    eps = episodes.generate_objectnav_episodes(world, 2, 5)
    return Dataset(5, episodes.GENERATOR_VERSION,
                   (episodes.WorldRef(world.name, 0, world.content_hash()),),
                   tuple(episodes.make_lifelong_groups(eps))).to_dict()


def first_episode(d: dict[str, Any]) -> dict[str, Any]:
    episode: dict[str, Any] = d["groups"][0]["episodes"][0]
    return episode


def test_a_valid_file_round_trips(valid: dict[str, Any], tmp_path: Path) -> None:
    dataset = Dataset.from_dict(valid)
    save_dataset(dataset, tmp_path / "d.json")
    assert load_dataset(tmp_path / "d.json") == dataset


@pytest.mark.parametrize("case", [
    "list", "number", "string", "null", "empty", "worlds_int", "groups_int", "missing_keys",
    "start_dict", "floor_text", "start_short", "huge_float",
])
def test_malformed_json_is_a_value_error(case: str, valid: dict[str, Any],
                                         tmp_path: Path) -> None:
    d = json.loads(json.dumps(valid))
    content: Any = {
        "list": [valid], "number": 5, "string": "x", "null": None, "empty": {},
        "worlds_int": {**d, "worlds": 5}, "groups_int": {**d, "groups": [1, 2]},
    }.get(case, d)
    if case == "missing_keys":
        d["groups"][0]["episodes"][0] = {"episode_id": "x"}
    elif case == "start_dict":
        first_episode(d)["start_xyz"] = {}
    elif case == "floor_text":
        first_episode(d)["floor"] = "one"
    elif case == "start_short":
        first_episode(d)["start_xyz"] = [0, 0]
    elif case == "huge_float":
        first_episode(d)["floor_z"] = 10**400
    path = tmp_path / "e.json"
    path.write_text(json.dumps(content))
    with pytest.raises(ValueError, match=r"dataset|malformed"):
        load_dataset(path)


@pytest.mark.parametrize("raw", [b"{not json", b"", b"\xff\xfe{}", b"[" * 100_000,
                                 b'{"seed": ' + b"9" * 10_000 + b"}"])
def test_bytes_that_are_not_json_are_a_value_error(raw: bytes, tmp_path: Path) -> None:
    path = tmp_path / "e.json"
    path.write_bytes(raw)
    with pytest.raises(ValueError):
        load_dataset(path)


def test_oversized_files_are_refused_unread(monkeypatch: pytest.MonkeyPatch,
                                            tmp_path: Path) -> None:
    monkeypatch.setattr(episodes, "MAX_DATASET_BYTES", 100)
    path = tmp_path / "e.json"
    path.write_bytes(b" " * 200 + b"{}")
    with pytest.raises(ValueError, match="exceeds 100"):
        load_dataset(path)


def test_reset_episode_refuses_unknown_scenes_and_bad_starts(
    valid: dict[str, Any], tmp_path: Path
) -> None:
    session = SimSession(SimConfig(width=32, height=24), 0.25)
    d = json.loads(json.dumps(valid))
    first_episode(d)["scene"] = "nowhere"
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(d))
    ep_id = first_episode(d)["episode_id"]
    with pytest.raises(ValueError, match="names scene 'nowhere'"):
        session.reset_episode(str(path), ep_id)
    d = json.loads(json.dumps(valid))
    first_episode(d)["start_xyz"] = [math.nan, 0.0, 0.0]
    path.write_text(json.dumps(d, allow_nan=True))
    with pytest.raises(ValueError, match="finite"):
        session.reset_episode(str(path), ep_id)
    with pytest.raises(ValueError, match="does not exist"):
        session.reset_episode(str(tmp_path / ("x" * 100)), ep_id)
    assert not session.loaded  # nothing half-loaded


def test_recent_worlds_come_from_the_cache(monkeypatch: pytest.MonkeyPatch) -> None:
    import sim_bridge.session as session_module
    monkeypatch.setattr(session_module, "WORLD_CACHE_SIZE", 1)
    calls: list[int] = []

    def counting(seed: int) -> Any:
        calls.append(seed)
        return generate_world(seed)
    monkeypatch.setattr(session_module, "generate_world", counting)
    session = SimSession(SimConfig(width=32, height=24), 0.25)
    first = session.generate(3)
    assert session.generate(3) is first and calls == [3]
    session.generate(4)  # evicts 3
    session.generate(3)
    assert calls == [3, 4, 3]
