"""The fuzz generator (oval_testing.fuzz): reproducible, on the wire, bounded, and it covers the
malformations the nodes must refuse (no ROS context needed)."""

from __future__ import annotations

import array
import copy
import json
import math
from collections import Counter
from typing import Any

import pytest
from rclpy.serialization import deserialize_message, serialize_message

from oval_testing.fuzz import Fuzzer, FuzzLimits, Mutation, apply, bad_strings, get_field, leaves
from oval_testing.fuzz_graph import TARGETS, Target, sample_of, valid_dataset

STAMP = 1_700_000_000_000_000_000
COUNT = 200
# Smaller than the defaults so the file runs in seconds; every bound scales with them.
LIMITS = FuzzLimits(max_bytes=256 << 10, max_items=256, max_string=4096)


@pytest.fixture(scope="module")
def fuzzer() -> Fuzzer:
    return Fuzzer(3, LIMITS, valid_dataset=valid_dataset(3))


@pytest.fixture(scope="module")
def streams(fuzzer: Fuzzer) -> dict[str, tuple[Any, list[Mutation]]]:
    out = {}
    for t in TARGETS:
        sample = sample_of(t, STAMP)
        out[t.name] = (sample, fuzzer.mutations(t.name, sample, COUNT)
                       if t.kind != "frame" else
                       [m for m, _ in zip(fuzzer.stream(t.name, sample, frame=True),
                                          range(COUNT), strict=False)])
    return out


def test_streams_are_reproducible_per_seed_and_interface(fuzzer: Fuzzer) -> None:
    target = next(t for t in TARGETS if t.name == "camera/pose")
    sample = sample_of(target, STAMP)
    first = [(m.family, m.detail) for m in fuzzer.mutations("camera/pose", sample, 50)]
    again = Fuzzer(3, LIMITS).mutations("camera/pose", sample, 80)
    assert first == [(m.family, m.detail) for m in again[:50]]  # a prefix of a longer run
    other_seed = [(m.family, m.detail)
                  for m in Fuzzer(4, LIMITS).mutations("camera/pose", sample, 50)]
    other_name = [(m.family, m.detail) for m in fuzzer.mutations("odom", sample, 50)]
    assert first != other_seed and first != other_name


def test_every_mutation_applies_serialises_and_stays_bounded(
    streams: dict[str, tuple[Any, list[Mutation]]],
) -> None:
    limit = LIMITS.max_bytes
    for name, (sample, mutations) in streams.items():
        pristine = copy.deepcopy(sample)  # compared by fields: CDR padding bytes vary
        for m in mutations:
            msg = apply(sample, m, {"maps": "/tmp/m", "episodes": "/tmp/e"})
            wire = serialize_message(msg)  # raises for a value outside its wire type
            # The bound plus the valid rest of the message (strings, a 4096-byte header).
            assert len(wire) <= 2 * limit + 64 * 1024, (name, m.family, len(wire))
            back = deserialize_message(wire, type(msg))
            assert type(back) is type(msg)
            for ref in m.files:
                assert len(ref.content) <= limit, (name, m.family)
        assert sample == pristine, f"{name}: apply changed the sample"


def test_the_reported_attacks_are_in_the_streams(
    streams: dict[str, tuple[Any, list[Mutation]]],
) -> None:
    def values(name: str, path: str) -> list[Any]:
        sample, mutations = streams[name]
        return [get_field(apply(sample, m), path) for m in mutations]

    resolutions = values("map", "info.resolution")
    assert any(0.0 < r < 1e-6 for r in resolutions), "tiny map resolutions"
    assert any(math.isnan(r) for r in resolutions) and any(r <= 0.0 for r in resolutions)
    quats = values("camera/pose", "pose.orientation")
    assert any(math.isnan(q.w) for q in quats), "NaN quaternions"
    assert any(0.0 < math.hypot(q.w, q.x, q.y, q.z) != 1.0
               and math.isfinite(q.w) for q in quats), "unnormalised quaternions"
    points = values("camera/pose", "pose.position")
    assert any(p.x == 1e5 or p.y == 1e5 for p in points), "poses 1e5 m away"
    assert any(math.isinf(v) or math.isnan(v) for p in points for v in (p.x, p.y, p.z))
    def parsed(content: bytes) -> Any:
        try:
            return json.loads(content)
        except (ValueError, RecursionError):  # the raw cases: not JSON at all
            return None
    contents = [parsed(f.content) for m in streams["sim/reset"][1] for f in m.files]
    assert any(isinstance(c, list) for c in contents), "an episode file holding a JSON list"
    assert None in contents, "episode files that are not JSON"


def test_families_cover_sizes_encodings_strings_and_stamps(
    streams: dict[str, tuple[Any, list[Mutation]]],
) -> None:
    depth, mutations = streams["camera/depth/image_raw"]
    families = Counter(m.family for m in mutations)
    for family in ("image.dims", "image.step", "image.data_length", "image.encoding",
                   "image.resized", "image.values", "header.stamp", "header.frame_id",
                   "frame.stamp", "combo"):
        assert families[family] > 0, family
    images = [apply(depth, m) for m in mutations]
    assert any(len(i.data) != i.step * i.height for i in images), "inconsistent data length"
    assert any(i.encoding != "32FC1" for i in images), "wrong encodings"
    secs = {i.header.stamp.sec for i in images}
    assert 0 in secs and -1 in secs and max(secs) >= depth.header.stamp.sec + 10**6
    assert any(m.scope == "frame" for m in mutations)

    goals = [apply(streams["navigation/request_goal"][0], m).goal
             for m in streams["navigation/request_goal"][1]]
    assert "" in goals and any(len(g) >= LIMITS.max_string for g in goals)
    assert any(any(ord(c) < 0x20 for c in g) for g in goals), "non-printable goals"
    assert all("\ud800" not in s for s in bad_strings(FuzzLimits()))
    assert all(len(s) <= 64 for s in bad_strings(FuzzLimits(max_string=64)))


def test_huge_arrays_are_bounded_by_the_limits() -> None:
    limits = FuzzLimits(max_bytes=4096, max_items=32, max_string=64)
    target = Target("memory/entries", "topic", ("navigation",))
    sample = sample_of(target, STAMP)
    for m in Fuzzer(0, limits).mutations(target.name, sample, 300):
        msg = apply(sample, m)
        assert len(msg.entries) <= 32
        for e in msg.entries:
            assert len(e.histogram) <= 4096 and len(e.labels) <= 32
            assert len(e.label) <= 64 * 4


def test_leaves_walk_nested_messages_and_sequences() -> None:
    sample = sample_of(Target("detections", "frame", ()), STAMP)
    paths = dict(leaves(sample))
    assert paths["header.stamp.sec"] == "int32"
    assert paths["detections"] == "sequence<msg>"
    assert paths["detections[0].box.width"] == "uint32"
    assert paths["detections[0].score"] == "float"


def test_int8_grids_are_arrays_not_lists(streams: dict[str, tuple[Any, list[Mutation]]]) -> None:
    # A 4 MB grid as a Python list would cost ~30x its size while being built.
    for m in streams["map"][1]:
        for path, value in m.assignments:
            if path == "data":
                assert isinstance(value, (array.array, bytes)), m.family
