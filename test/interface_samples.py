"""Deterministic, fully populated instances of any rosidl message (for round-trip tests)."""

from __future__ import annotations

import hashlib
import importlib
import random
import re
from typing import Any

MESSAGES = [
    "Detection", "Detections", "MemoryEntry", "MemoryEntryArray", "Frontier", "FrontierArray",
    "NavigationStatus", "SegmentationClasses",
]
SERVICES = [
    "RequestGoal", "QueryMemory", "RemoveMemoryEntry", "MemoryStore", "MapFile", "ExecuteAction",
    "SimReset", "EvaluateStop",
]
# Actions: their Goal, Result and Feedback messages (over DDS in test_goal_action.py).
ACTIONS = ["FindObject"]

_INTS = {"uint8": 255, "uint16": 65535, "uint32": 2**32 - 1, "uint64": 2**63, "int8": 127,
         "int16": 32767, "int32": 2**31 - 1, "int64": 2**62, "octet": 255, "char": 127}


def _resolve(type_name: str) -> type:
    pkg, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def _value(type_name: str, rng: random.Random) -> Any:
    if m := re.fullmatch(r"sequence<(.+?)(?:, \d+)?>", type_name):
        return [_value(m.group(1), rng) for _ in range(rng.randint(1, 3))]
    if m := re.fullmatch(r"(.+)\[(\d+)\]", type_name):
        return [_value(m.group(1), rng) for _ in range(int(m.group(2)))]
    if type_name in _INTS:
        return rng.randint(0, _INTS[type_name])
    if type_name in ("float", "double"):
        return rng.randint(-4000, 4000) / 8.0  # exact in float32
    if type_name == "boolean":
        return rng.random() < 0.5
    if type_name.startswith("string"):
        return "".join(rng.choice("abc xyz_é") for _ in range(rng.randint(0, 12)))
    return fill(_resolve(type_name)(), rng)


def fill(msg: Any, rng: random.Random) -> Any:
    """Set every field of ``msg`` (recursively) from ``rng``."""
    for field, type_name in msg.get_fields_and_field_types().items():
        setattr(msg, field, _value(type_name, rng))
    return msg


def sample(cls: type, seed: int) -> Any:
    """A fully populated instance of message class ``cls`` from ``seed``."""
    return fill(cls(), random.Random(seed))


def seed_of(msg: Any) -> int:
    """A seed derived from a message's field values (so a response proves the request)."""
    return int.from_bytes(hashlib.sha256(repr(msg).encode()).digest()[:4], "little")
