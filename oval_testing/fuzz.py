"""Seeded malformed inputs for every message and request the nodes consume (no ROS import).

A :class:`Fuzzer` turns a valid sample of an interface's type into a stream of
:class:`Mutation` objects: named sets of field assignments (``"header.stamp.sec"``,
``"detections[0].score"``, ``"k[4]"``) that :func:`apply` writes into a fresh copy of the
sample. Samples are duck-typed rosidl objects (``get_fields_and_field_types()``), so this
module builds no message itself and needs no ROS context; the caller builds the samples
(see :mod:`oval_testing.fuzz_graph`).

Each type has hand-written families for what a careless or hostile publisher sends —
NaN / inf / huge / negative numbers, tiny and huge resolutions and dimensions, data
lengths that disagree with width * height * step, wrong encodings, empty / huge /
non-printable strings, huge arrays, wrong frame ids, far-future / negative / zero stamps,
poses 1e5 m away, unnormalised and NaN quaternions, absurd paths and file contents — plus
a type-driven family that sets any leaf field to an extreme value of its wire type, and
combinations of two or three mutations. Every value is representable on the wire (no
integer outside its type's range, no unencodable string), and every mutation is bounded
by :class:`FuzzLimits`, so the fuzz itself cannot exhaust memory.

The stream of an interface depends only on the seed, the interface's name and the sample:
``Fuzzer(seed).mutations(name, sample, n)`` is reproducible and its first k items do not
depend on n.
"""

from __future__ import annotations

import array
import copy
import json
import math
import random
import re
import struct
import zlib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

from oval_ros.robot import DEFAULT_ROBOT

NAN, INF = math.nan, math.inf

# Integer wire types: (min, max).
INT_RANGES: dict[str, tuple[int, int]] = {
    "boolean": (0, 1), "octet": (0, 255), "char": (0, 255), "uint8": (0, 255),
    "int8": (-128, 127), "uint16": (0, 2**16 - 1), "int16": (-(2**15), 2**15 - 1),
    "uint32": (0, 2**32 - 1), "int32": (-(2**31), 2**31 - 1), "uint64": (0, 2**64 - 1),
    "int64": (-(2**63), 2**63 - 1),
}
FLOAT32_MAX = 3.4028234663852886e38
# Doubles a publisher can send; float32 fields get those that survive the cast (1e300 -> inf).
DOUBLE_SPECIALS = (NAN, INF, -INF, 0.0, -0.0, 1e300, -1e300, 1e-300, 5e-324, 1e5, -1e5,
                   1e9, -1.0, 1.7976931348623157e308)
FLOAT_SPECIALS = (NAN, INF, -INF, 0.0, -0.0, FLOAT32_MAX, -FLOAT32_MAX, 1e-38, 1e-45, 1e5,
                  -1e5, 1e9, -1.0)
# Junk, injection and edge-case words (the nodes' vocabulary rules must cope with them).
WORDS = ("cup", "chair", "wall", "floor", "ceiling", "various objects", "room", "the",
         "a", "of", "object", "thing", "nan", "inf", "null", "None", "true", "-1", "0",
         "1e999", "{}", "[]", "%s%n%x", "{0}{1!r}", "'; DROP TABLE entries; --", "\\",
         "../../etc/passwd", "/dev/zero", "CUP", "Cup!!!", "?!.,;:", "cupboard", "cup's")


@dataclass(frozen=True)
class FuzzLimits:
    """Bounds of every generated value.

    Args:
        max_bytes: largest byte / number array in one message (bytes).
        max_items: longest generated list of sub-messages or strings.
        max_string: longest generated string (characters).
    """

    max_bytes: int = 4 << 20
    max_items: int = 2048
    max_string: int = 65536

    def __post_init__(self) -> None:
        if min(self.max_bytes, self.max_items, self.max_string) < 16:
            raise ValueError("fuzz limits must be >= 16")


@dataclass(frozen=True)
class FileRef:
    """A file the harness writes before a request uses it: ``folder`` (a name the harness
    maps to a directory, e.g. "episodes" or "maps") / ``name`` with ``content``."""

    folder: str
    name: str
    content: bytes


@dataclass(frozen=True)
class Mutation:
    """One malformed input: a family name, a short description and the assignments.

    An assignment's value may be a :class:`FileRef` (the harness puts the file in place
    and writes its path) or, for a string field, a template ``"{folder}/name"`` that
    :func:`apply` fills with the harness's folders.
    """

    family: str
    detail: str
    assignments: tuple[tuple[str, Any], ...]
    files: tuple[FileRef, ...] = ()
    # "message": the assignments are for the message under test; "frame": for every
    # message of its frame (a whole frame stamped oddly, so it still synchronises).
    scope: str = "message"

    def size(self) -> int:
        """Bytes and items the assignments hold (roughly what the message grows by)."""
        return sum(_size_of(v) for _, v in self.assignments)


def _size_of(value: Any) -> int:
    if isinstance(value, (bytes, bytearray, str)):
        return len(value)
    if isinstance(value, array.array):
        return len(value) * value.itemsize
    if isinstance(value, (list, tuple)):
        return sum(_size_of(v) for v in value) + len(value)
    return 8


# -- applying ---------------------------------------------------------------------------
_PATH = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?")


def _steps(path: str) -> list[tuple[str, int | None]]:
    out: list[tuple[str, int | None]] = []
    for part in path.split("."):
        m = _PATH.fullmatch(part)
        if m is None:
            raise ValueError(f"bad field path {path!r}")
        out.append((m.group(1), int(m.group(2)) if m.group(2) is not None else None))
    return out


def get_field(msg: Any, path: str) -> Any:
    """The value at a dotted path (``a.b[2].c``)."""
    obj = msg
    for name, index in _steps(path):
        obj = getattr(obj, name)
        if index is not None:
            obj = obj[index]
    return obj


def set_field(msg: Any, path: str, value: Any) -> None:
    """Assign ``value`` at a dotted path; an indexed last step assigns one element."""
    steps = _steps(path)
    obj = msg
    for name, index in steps[:-1]:
        obj = getattr(obj, name)
        if index is not None:
            obj = obj[index]
    name, index = steps[-1]
    if index is None:
        setattr(obj, name, value)
    else:
        getattr(obj, name)[index] = value


def apply(sample: Any, mutation: Mutation, folders: dict[str, str] | None = None) -> Any:
    """A deep copy of ``sample`` with the mutation's assignments (templates filled).

    An assignment into a sequence element that an earlier one removed (a combination that
    first empties ``detections``, then sets ``detections[0].score``) is skipped.
    """
    msg = copy.deepcopy(sample)
    for path, value in mutation.assignments:
        if isinstance(value, str) and folders and value.startswith("{"):
            value = _fill(value, folders)
        if _reachable(msg, path):
            set_field(msg, path, value)
    return msg


def _reachable(msg: Any, path: str) -> bool:
    obj = msg
    for name, index in _steps(path)[:-1]:
        obj = getattr(obj, name)
        if index is not None:
            if index >= len(obj):
                return False
            obj = obj[index]
    return True


def _fill(template: str, folders: dict[str, str]) -> str:
    for key, folder in folders.items():
        template = template.replace("{" + key + "}", folder)
    return template


# -- values -----------------------------------------------------------------------------
def bad_strings(limits: FuzzLimits) -> tuple[str, ...]:
    """Strings every string field is tried with (all UTF-8 encodable)."""
    n = limits.max_string
    return tuple(text for text in (
        "", " ", "\t\n\r", "x" * 64, "x" * 65, "x" * 1025, "a" * n, "🙂" * (n // 4),
        "cup\x00evil", "\x01\x02\x03\x1b[31mred", "\x7f\x7f", "line\nbreak", "ünïcödé",
        "\u202egoal", "\u200b\u200b", "e\u0301\u0301\u0301", "杯子", "cup " * (n // 8),
        " ".join(WORDS), "the the the the", "a cup of a cup of a cup of a cup", *WORDS,
    ) if len(text) <= n)


def _bad_string(rng: random.Random, limits: FuzzLimits) -> str:
    choices = bad_strings(limits)
    roll = rng.random()
    if roll < 0.25:  # the classic three, often: empty, longest, control characters
        return rng.choice(("", "a" * limits.max_string, "\x01\x02\x03\x1b[31mred"))
    if roll < 0.4:  # random printable and control characters
        length = min(rng.choice((1, 8, 64, 300)), limits.max_string)
        return "".join(chr(rng.choice((rng.randint(1, 31), rng.randint(32, 126),
                                       rng.randint(0xA0, 0xD7FF))))
                       for _ in range(length))
    return rng.choice(choices)


def _bad_float(rng: random.Random, f32: bool = False) -> float:
    if rng.random() < 0.1:
        return rng.uniform(-1e6, 1e6)
    return rng.choice(FLOAT_SPECIALS if f32 else DOUBLE_SPECIALS)


def _bad_int(rng: random.Random, type_name: str) -> int:
    lo, hi = INT_RANGES[type_name]
    return rng.choice((lo, hi, 0, 1, hi // 2 + 1, rng.randint(lo, hi),
                       max(lo, -1), min(hi, 2**31)))


def _float32_bytes(values: Sequence[float]) -> bytes:
    return struct.pack(f"<{len(values)}f", *values)


def _stamp_fields(rng: random.Random, sec: int) -> tuple[int, int, str]:
    """A malformed (sec, nanosec) pair relative to a valid ``sec`` and what it is."""
    cases = (
        (0, 0, "zero"), (-1, 0, "negative"), (-(2**31), 0, "int32 min"),
        (2**31 - 1, 999_999_999, "int32 max"), (sec, 2**32 - 1, "nanosec beyond 1 s"),
        (sec, 1_000_000_000, "nanosec = 1 s"), (sec + 10**6, 0, "1e6 s ahead"),
        (sec + 3, 0, "3 s ahead"), (max(sec - 3600, -(2**31)), 0, "1 h behind"),
        (sec - 1, 0, "1 s behind"), (sec, 1, "1 ns after"), (-1, 999_999_999, "-1 ns"),
    )
    s, ns, what = rng.choice(cases)
    return max(-(2**31), min(2**31 - 1, s)), ns, what


def _quaternions(rng: random.Random) -> tuple[tuple[float, float, float, float], str]:
    """(w, x, y, z) that is not a unit quaternion, or a valid but odd one."""
    k = rng.choice((0.5, 2.0, 1e10, 1.0005, 1.002, 1e-10))
    a = rng.uniform(-math.pi, math.pi)
    cases = (
        ((0.0, 0.0, 0.0, 0.0), "zero"), ((NAN, 0.0, 0.0, 0.0), "NaN w"),
        ((1.0, NAN, NAN, NAN), "NaN xyz"), ((INF, 0.0, 0.0, 0.0), "inf w"),
        ((1e300, 1e300, 1e300, 1e300), "1e300"),
        ((k * math.cos(a), 0.0, 0.0, k * math.sin(a)), f"unnormalised x{k:g}"),
        ((-1.0, 0.0, 0.0, 0.0), "w = -1 (identity)"),
        ((0.0, 1.0, 0.0, 0.0), "upside down"),
        ((0.5, 0.5, 0.5, 0.5), "axes permuted"),
        ((5e-324, 0.0, 0.0, 5e-324), "subnormal"),
    )
    return rng.choice(cases)


def _positions(rng: random.Random) -> tuple[tuple[float, float, float], str]:
    v = rng.choice((1e5, -1e5, 1e4, 1e3, 1e300, -1e300, 1e9))
    z = DEFAULT_ROBOT.camera.height  # a camera's height for the cases that corrupt x or y
    cases = (
        ((v, 0.0, z), f"x = {v:g} m"), ((0.0, v, z), f"y = {v:g} m"),
        ((0.0, 0.0, v), f"z = {v:g} m"), ((v, v, v), f"all {v:g} m"),
        ((NAN, 0.0, z), "x NaN"), ((0.0, INF, z), "y inf"),
        ((0.0, 0.0, -INF), "z -inf"), ((5e-324, -0.0, z), "subnormal"),
    )
    return rng.choice(cases)


def _frame_id(rng: random.Random, limits: FuzzLimits) -> str:
    return rng.choice(("", "odom", "base_link", "/map", "map ", "MAP", "camera_link",
                       "world", "map\x00", "x" * limits.max_string, "🙂",
                       _bad_string(rng, limits)))


# -- generic, type-driven mutations -----------------------------------------------------
_SEQ = re.compile(r"sequence<(.+?)(?:, ?\d+)?>")
_ARR = re.compile(r"(.+)\[(\d+)\]")


def _base(type_name: str) -> str:
    return re.sub(r"<=\d+$", "", type_name)  # bounded strings: string<=N


def leaves(sample: Any, prefix: str = "") -> list[tuple[str, str]]:
    """(path, wire type) of every primitive field, array and sequence of ``sample``,
    descending into nested messages and into the first element of message sequences."""
    out: list[tuple[str, str]] = []
    for name, type_name in sample.get_fields_and_field_types().items():
        path = f"{prefix}{name}"
        t = _base(type_name)
        seq = _SEQ.fullmatch(t)
        inner = _base(seq.group(1)) if seq else None
        if inner is not None and "/" in inner:
            items = getattr(sample, name)
            out.append((path, "sequence<msg>"))
            if len(items):
                out += leaves(items[0], f"{path}[0].")
        elif "/" in t and not _ARR.fullmatch(t):
            out += leaves(getattr(sample, name), f"{path}.")
        else:
            out.append((path, t))
    return out


def _extreme(rng: random.Random, type_name: str, current: Any, limits: FuzzLimits) -> Any:
    """An extreme value of a wire type (lists for arrays and sequences)."""
    if type_name == "boolean":
        return not bool(current)
    if type_name in INT_RANGES:
        return _bad_int(rng, type_name)
    if type_name in ("float", "double"):
        return _bad_float(rng, f32=type_name == "float")
    if type_name.startswith("string") or type_name.startswith("wstring"):
        return _bad_string(rng, limits)
    if type_name == "sequence<msg>":
        items = list(current)
        if not items or rng.random() < 0.4:
            return []
        count = min(rng.choice((2, 64, limits.max_items)), limits.max_items)
        return [copy.deepcopy(items[i % len(items)]) for i in range(count)]
    if m := _ARR.fullmatch(type_name):
        inner, n = _base(m.group(1)), int(m.group(2))
        return [_extreme(rng, inner, None, limits) for _ in range(n)]
    if m := _SEQ.fullmatch(type_name):
        inner = _base(m.group(1))
        if inner in ("uint8", "octet", "char", "int8"):
            n = min(rng.choice((0, 1, 7, 1000, limits.max_bytes)), limits.max_bytes)
            data = rng.randbytes(n) if n <= 4096 else bytes([rng.randrange(256)]) * n
            return data if inner != "int8" else array.array("b", data)
        per_item = 8 if inner in ("double", "int64", "uint64") else 4
        if inner.startswith("string"):
            per_item = 64
        count = rng.choice((0, 1, 3, min(limits.max_items, limits.max_bytes // per_item)))
        value = _extreme(rng, inner, None, limits)
        if inner.startswith("string") and count > 16:
            value = value[:64]
        return [value] * count
    raise ValueError(f"no extreme value for type {type_name!r}")


def generic(rng: random.Random, sample: Any, limits: FuzzLimits) -> Mutation:
    """Any one leaf field set to an extreme value of its wire type."""
    fields = leaves(sample)
    if not fields:
        return Mutation("generic.none", "message without fields", ())
    path, type_name = rng.choice(fields)
    value = _extreme(rng, type_name, get_field(sample, path), limits)
    return Mutation(f"generic.{type_name.split('[')[0].split('<')[0]}",
                    f"{path} = {_show(value)}", ((path, value),))


def _show(value: Any) -> str:
    if isinstance(value, (bytes, bytearray)):
        return f"<{len(value)} bytes>"
    if isinstance(value, (list, tuple)):
        return f"<{len(value)} items>"
    if isinstance(value, str):
        return repr(value if len(value) <= 24 else value[:24] + "...") + (
            f" ({len(value)} chars)" if len(value) > 24 else "")
    return repr(value)


# -- hand-written families --------------------------------------------------------------
Family = Callable[[random.Random, Any, FuzzLimits], Mutation]


def _header_family(prefix: str = "header.") -> list[Family]:
    def stamp(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        sec, ns, what = _stamp_fields(rng, int(get_field(s, prefix + "stamp.sec")))
        return Mutation("header.stamp", what, ((prefix + "stamp.sec", sec),
                                               (prefix + "stamp.nanosec", ns)))

    def frame(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        fid = _frame_id(rng, lim)
        return Mutation("header.frame_id", _show(fid), ((prefix + "frame_id", fid),))
    return [stamp, frame]


def _frame_stamp(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
    """A whole frame (every stream of it) stamped oddly: it still synchronises, so the odd
    time reaches the nodes' jump checks, stamp guards and the navigation's frame sync."""
    sec, ns, what = _stamp_fields(rng, int(s.header.stamp.sec))
    return Mutation("frame.stamp", what, (("header.stamp.sec", sec),
                                          ("header.stamp.nanosec", ns)), scope="frame")


_IMAGE_ENCODINGS = {"rgb8": 3, "bgr8": 3, "mono8": 1, "32FC1": 4, "16UC1": 2, "32SC1": 4,
                    "rgba8": 4, "mono16": 2, "8UC3": 3, "64FC1": 8, "32FC3": 12}


def _image_families() -> list[Family]:
    def row_bytes(s: Any) -> int:
        return int(s.width) * _IMAGE_ENCODINGS.get(s.encoding, 1)

    def dims(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        w, h = rng.choice(((0, s.height), (s.width, 0), (0, 0), (2**32 - 1, s.height),
                           (s.width, 2**32 - 1), (2**31, 2**31), (65536, 65536),
                           (s.height, s.width), (1, 1)))
        return Mutation("image.dims", f"{w}x{h}, data and step unchanged",
                        (("width", w), ("height", h)))

    def step(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        rb = row_bytes(s)
        st = rng.choice((0, 1, rb - 1, rb + 1, 2**32 - 1, 2 * rb))
        return Mutation("image.step", f"step {st} (row {rb} bytes), data unchanged",
                        (("step", st),))

    def data_len(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        n = len(s.data)
        m = min(rng.choice((0, 1, n - 1, n + 1, n // 2, 2 * n, lim.max_bytes)), lim.max_bytes)
        data = (bytes(s.data) * (m // max(n, 1) + 1))[:m]
        return Mutation("image.data_length", f"{m} bytes for {n}", (("data", data),))

    def encoding(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        enc = rng.choice((*(e for e in _IMAGE_ENCODINGS if e != s.encoding), "", "32fc1",
                          "RGB8", "yuv422", "bayer_rggb8", "jpeg", "x" * 300,
                          _bad_string(rng, lim)))
        return Mutation("image.encoding", _show(enc), (("encoding", enc),))

    def consistent(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        # A well-formed image whose size disagrees with camera_info and the other streams.
        px = _IMAGE_ENCODINGS.get(s.encoding, 1)
        biggest = max(1, math.isqrt(lim.max_bytes // px))
        w, h = rng.choice(((1, 1), (1, 4096), (4096, 1), (2 * s.width, 2 * s.height),
                           (s.width + 1, s.height), (biggest, biggest), (s.height, s.width)))
        w, h = min(w, lim.max_bytes // px), min(h, lim.max_bytes // (px * w))
        pad = rng.choice((0, 0, 3))
        st = w * px + pad
        data = (bytes(s.data) * ((st * h) // max(len(s.data), 1) + 1))[:st * h]
        return Mutation("image.resized", f"{w}x{h} step {st}, consistent",
                        (("width", w), ("height", h), ("step", st), ("data", data)))

    def endian(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        v = rng.choice((1, 255))
        return Mutation("image.bigendian", f"is_bigendian = {v}", (("is_bigendian", v),))

    def values(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        n = len(s.data)
        if s.encoding in ("32FC1", "32FC3"):
            v = rng.choice((NAN, INF, -INF, -1.0, -1e-3, 0.0, FLOAT32_MAX, 1e-45, 1e4))
            kind = rng.choice(("all", "random bits", "one"))
            if kind == "all":
                data = _float32_bytes([v]) * (n // 4)
            elif kind == "random bits":
                data = rng.randbytes(n)
            else:
                data = bytes(s.data[:4 * (n // 8)]) + _float32_bytes([v]) + bytes(
                    s.data[4 * (n // 8) + 4:])
            return Mutation("image.values", f"{kind} {v:g}" if kind != "random bits"
                            else kind, (("data", data),))
        fill = rng.choice((b"\x00", b"\xff", b"\x80", b"\x7f"))
        data = rng.randbytes(n) if rng.random() < 0.5 else fill * n
        return Mutation("image.values", f"{len(set(data))} byte values", (("data", data),))
    return [dims, step, data_len, encoding, consistent, endian, values, *_header_family()]


def _camera_info_families() -> list[Family]:
    def size(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        w, h = rng.choice(((0, 0), (0, s.height), (2**32 - 1, 2**32 - 1),
                           (2 * s.width, 2 * s.height), (s.height, s.width), (1, 1),
                           (65536, 65536)))
        return Mutation("camera_info.size", f"{w}x{h}", (("width", w), ("height", h)))

    def k_entry(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        i = rng.choice((0, 2, 4, 5, 0, 4, 1, 8))
        v = rng.choice((NAN, INF, -INF, 0.0, -1.0, -500.0, 1e-300, 1e-6, 1e300, 1e6, 0.5,
                        -1e5, 1e5))
        return Mutation("camera_info.k", f"k[{i}] = {v:g}", ((f"k[{i}]", v),))

    def k_all(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        v = rng.choice((0.0, NAN, INF, 1.0))
        return Mutation("camera_info.k_all", f"k = [{v:g}] * 9", (("k", [v] * 9),))

    def distortion(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        n = min(rng.choice((0, 1, 5, 8, 14, 4096)), lim.max_items)
        v = rng.choice((0.0, 0.1, NAN, INF, -1e300))
        model = rng.choice(("plumb_bob", "rational_polynomial", "equidistant", "",
                            _bad_string(rng, lim)))
        return Mutation("camera_info.distortion", f"{model[:16]!r} d = [{v:g}] * {n}",
                        (("d", [v] * n), ("distortion_model", model)))

    def rp(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        which, n = rng.choice((("r", 9), ("p", 12)))
        v = rng.choice((NAN, INF, 0.0, 1e300))
        return Mutation("camera_info.r_p", f"{which} = [{v:g}] * {n}", ((which, [v] * n),))

    def binning(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        b = rng.choice((0, 1, 2, 2**32 - 1))
        return Mutation("camera_info.binning_roi", f"binning {b}, odd roi",
                        (("binning_x", b), ("binning_y", b),
                         ("roi.x_offset", 2**32 - 1), ("roi.width", 2**32 - 1),
                         ("roi.do_rectify", True)))
    return [size, k_entry, k_all, distortion, rp, binning, *_header_family()]


def _pose_families(prefix: str) -> list[Family]:
    def position(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        (x, y, z), what = _positions(rng)
        p = prefix + "position."
        return Mutation("pose.position", what, ((p + "x", x), (p + "y", y), (p + "z", z)))

    def orientation(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        (w, x, y, z), what = _quaternions(rng)
        q = prefix + "orientation."
        return Mutation("pose.orientation", what,
                        ((q + "w", w), (q + "x", x), (q + "y", y), (q + "z", z)))
    return [position, orientation, position, orientation]


def _pose_stamped_families() -> list[Family]:
    return [*_pose_families("pose."), *_header_family()]


def _detections_families() -> list[Family]:
    def empty(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        return Mutation("detections.empty", "no detections", (("detections", []),))

    def many(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        n = min(rng.choice((64, 512, lim.max_items)), lim.max_items)
        items = [copy.deepcopy(s.detections[i % len(s.detections)]) for i in range(n)]
        return Mutation("detections.many", f"{n} copies", (("detections", items),))

    def label(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        text = _bad_string(rng, lim)
        return Mutation("detections.label", _show(text), (("detections[0].label", text),))

    def score(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        v = rng.choice((NAN, INF, -INF, -1.0, 0.0, 2.0, FLOAT32_MAX, 1e-45))
        return Mutation("detections.score", f"{v:g}", (("detections[0].score", v),))

    def box(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        big = 2**32 - 1
        x, y, w, h = rng.choice(((0, 0, 0, 0), (0, 0, big, big), (big, big, big, big),
                                 (big, 0, 1, 1), (10_000, 10_000, 5, 5), (0, 0, 1, 1),
                                 (0, 0, 100_000, 1), (2**31, 2**31, 2**31, 2**31)))
        b = "detections[0].box."
        return Mutation("detections.box", f"({x}, {y}) {w}x{h}",
                        ((b + "x_offset", x), (b + "y_offset", y), (b + "width", w),
                         (b + "height", h), (b + "do_rectify", rng.random() < 0.5)))
    return [empty, many, label, score, box, label, score, box, *_header_family()]


def _classes_families() -> list[Family]:
    def lengths(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        n = len(s.ids)
        a, b, c = rng.choice(((n, n - 1, n), (n, n, 0), (0, n, n), (n + 1, n, n)))
        return Mutation("classes.lengths", f"{a}/{b}/{c} items",
                        (("ids", list(s.ids)[:a] + [7] * max(0, a - n)),
                         ("categories", list(s.categories)[:b]),
                         ("color_names", list(s.color_names)[:c])))

    def ids(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        v = rng.choice((-1, 0, -(2**31), 2**31 - 1, int(s.ids[0]) if len(s.ids) else 0))
        return Mutation("classes.ids", f"every id = {v}", (("ids", [v] * len(s.ids)),))

    def names(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        text = _bad_string(rng, lim)
        which = rng.choice(("categories", "color_names"))
        return Mutation("classes.names", f"{which} = {_show(text)}",
                        ((which, [text] * len(s.ids)),))

    def many(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        n = lim.max_items
        return Mutation("classes.many", f"{n} classes",
                        (("ids", list(range(n))), ("categories", ["cup"] * n),
                         ("color_names", ["red"] * n)))
    return [lengths, ids, names, many, *_header_family()]


def _grid_families() -> list[Family]:
    def resolution(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        v = rng.choice((0.0, -0.05, NAN, INF, -INF, 1e-38, 1e-30, 1e-9, 1e-6, 1e-4, 1e-3,
                        1e3, FLOAT32_MAX))
        return Mutation("grid.resolution", f"{v:g} m", (("info.resolution", v),))

    def size(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        w, h = rng.choice(((0, 0), (s.info.height, s.info.width + 1), (2**32 - 1, 1),
                           (2**32 - 1, 2**32 - 1), (2**16, 2**16), (1, len(s.data) + 1)))
        return Mutation("grid.size", f"{w}x{h} for {len(s.data)} cells",
                        (("info.width", w), ("info.height", h)))

    def consistent(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        side = math.isqrt(lim.max_bytes)
        w, h = rng.choice(((1, 1), (side, side), (1, lim.max_bytes), (lim.max_bytes, 1),
                           (0, 0)))
        fill = rng.choice((-1, 0, 100, 127, -128))
        return Mutation("grid.resized", f"{w}x{h} filled {fill}, consistent",
                        (("info.width", w), ("info.height", h),
                         ("data", array.array("b", bytes([fill & 0xFF]) * (w * h)))))

    def values(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        n = len(s.data)
        data = array.array("b", rng.randbytes(n))
        return Mutation("grid.values", "cells in -128..127", (("data", data),))

    def origin(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        if rng.random() < 0.5:
            (x, y, z), what = _positions(rng)
            p = "info.origin.position."
            return Mutation("grid.origin", what, ((p + "x", x), (p + "y", y), (p + "z", z)))
        (w, x, y, z), what = _quaternions(rng)
        q = "info.origin.orientation."
        return Mutation("grid.origin_rotation", what,
                        ((q + "w", w), (q + "x", x), (q + "y", y), (q + "z", z)))
    return [resolution, size, consistent, values, origin, resolution, origin,
            *_header_family()]


def _frontier_families() -> list[Family]:
    def position(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        (x, y, z), what = _positions(rng)
        p = "frontiers[0].position."
        return Mutation("frontiers.position", what, ((p + "x", x), (p + "y", y), (p + "z", z)))

    def many(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        n = min(rng.choice((0, 256, lim.max_items)), lim.max_items)
        items = []
        for i in range(n):
            f = copy.deepcopy(s.frontiers[0])
            f.id = rng.choice((i, 0, 2**32 - 1))
            f.position.x = f.position.x + rng.uniform(-1e3, 1e3)
            items.append(f)
        return Mutation("frontiers.many", f"{n} frontiers", (("frontiers", items),))

    def fields(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        v = rng.choice((0, 2**32 - 1, 1))
        return Mutation("frontiers.size_id", f"size = id = {v}",
                        (("frontiers[0].size", v), ("frontiers[0].id", v)))
    return [position, many, fields, position, *_header_family()]


def _entry_families() -> list[Family]:
    e = "entries[0]."

    def numbers(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        name = rng.choice(("confidence", "extent", "position.x", "position.y",
                           "position.z"))
        v = _bad_float(rng)
        return Mutation("entries.number", f"{name} = {v:g}", ((e + name, v),))

    def histogram(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        n = min(rng.choice((0, 1, 255, 257, lim.max_bytes // 16)), lim.max_bytes // 4)
        v = rng.choice((NAN, INF, -1.0, 0.0, FLOAT32_MAX))
        bins = rng.choice(([8, 8, 4], [0, 0, 0], [2**32 - 1] * 3, [1, 1, 1], [256, 256, 256]))
        return Mutation("entries.histogram", f"{n} x {v:g}, bins {bins}",
                        ((e + "histogram", [v] * n), (e + "histogram_bins", bins)))

    def labels(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        n, m = rng.choice(((2, 1), (0, 3), (lim.max_items, lim.max_items), (1, 1), (3, 3)))
        text = _bad_string(rng, lim)[:256]
        w = rng.choice((NAN, INF, -1.0, 0.0, 1e300, 1.0))
        return Mutation("entries.labels", f"{n} labels {text[:12]!r}, {m} weights {w:g}",
                        ((e + "labels", [text] * n), (e + "label_weights", [w] * m),
                         (e + "label", _bad_string(rng, lim))))

    def counts(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        sec, ns, what = _stamp_fields(rng, int(s.entries[0].last_seen.sec))
        v = rng.choice((0, 2**32 - 1))
        return Mutation("entries.counts", f"counts {v}, seen {what}",
                        ((e + "observations", v), (e + "rejections", v),
                         (e + "crop_count", v), (e + "id", rng.choice((0, 2**64 - 1))),
                         (e + "first_seen.sec", sec), (e + "first_seen.nanosec", ns),
                         (e + "scene_key", _bad_string(rng, lim))))

    def many(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        n = min(rng.choice((0, 128, lim.max_items // 2)), lim.max_items)
        dup = rng.random() < 0.5
        items = []
        for i in range(n):
            item = copy.deepcopy(s.entries[i % len(s.entries)])
            item.id = 7 if dup else i
            item.position.x = float(item.position.x) + rng.uniform(-1e4, 1e4)
            items.append(item)
        return Mutation("entries.many", f"{n} entries{' same id' if dup else ''}",
                        (("entries", items),))
    return [numbers, histogram, labels, counts, many, numbers, labels, *_header_family()]


def _odometry_families() -> list[Family]:
    def twist(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        name = rng.choice(("linear.x", "linear.y", "angular.z", "angular.x"))
        v = _bad_float(rng)
        return Mutation("odom.twist", f"{name} = {v:g}", ((f"twist.twist.{name}", v),))

    def covariance(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        v = rng.choice((NAN, INF, -1.0, 1e300))
        which = rng.choice(("pose.covariance", "twist.covariance"))
        return Mutation("odom.covariance", f"{which} = [{v:g}] * 36", ((which, [v] * 36),))

    def child(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        fid = _frame_id(rng, lim)
        return Mutation("odom.child_frame_id", _show(fid), (("child_frame_id", fid),))
    return [*_pose_families("pose.pose."), twist, covariance, child, *_header_family()]


def _twist_families() -> list[Family]:
    def component(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        names = ("linear.x", "linear.y", "linear.z", "angular.x", "angular.y", "angular.z")
        chosen = rng.sample(names, rng.randint(1, 3))
        vals = [_bad_float(rng) for _ in chosen]
        return Mutation("twist.component", ", ".join(
            f"{n} = {v:g}" for n, v in zip(chosen, vals, strict=True)),
            tuple(zip(chosen, vals, strict=True)))
    return [component]


# -- requests ---------------------------------------------------------------------------
def _string_field_family(fieldname: str, family: str) -> Family:
    def fam(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        text = _bad_string(rng, lim)
        return Mutation(family, f"{fieldname} = {_show(text)}", ((fieldname, text),))
    return fam


def _string_list_family(fieldname: str, family: str) -> Family:
    def fam(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        n = min(rng.choice((1, 3, 65, lim.max_items)), lim.max_items)
        text = _bad_string(rng, lim)
        if n > 64:
            text = text[:64]
        values = [text] * n if rng.random() < 0.5 else [
            _bad_string(rng, lim)[:256] for _ in range(min(n, 64))]
        return Mutation(family, f"{len(values)} x {_show(values[0])}",
                        ((fieldname, values),))
    return fam


def _action_code_family(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
    code = rng.choice((*range(6, 256), 255, 6, 7, 128)) if rng.random() < 0.9 else \
        rng.randint(0, 5)
    return Mutation("action.code", f"action {code}", (("action", code),))


def _position_request_family(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
    (x, y, z), what = _positions(rng)
    return Mutation("request.position", what, (("use_position", True), ("position.x", x),
                                               ("position.y", y), ("position.z", z)))


def _id_family(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
    v = rng.choice((0, 1, 2**63 - 1, 2**63, 2**64 - 1, rng.randint(0, 2**64 - 1), 7))
    return Mutation("request.id", f"id {v}", (("id", v),))


_PATHS = ("", ".", "..", "../x", "../../../../etc/passwd", "/etc/passwd", "/", "/tmp",
          "/dev/zero", "/dev/null", "/proc/self/status", "~", "$HOME/x", "x.yaml",
          "x.yaml.yaml", "x.pgm", "a/b/c/d", "a/../../b", "a" * 300, "a/" * 600,
          "-rf", "*", "x\x00y", "x\ny", "\u202ex", "nonexistent", "CON", "x " * 40)


def _path_family(fieldname: str, folder: str) -> Family:
    def fam(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        base = rng.choice(_PATHS) if rng.random() < 0.8 else _bad_string(rng, lim)
        if rng.random() < 0.3 and not base.startswith("/"):
            base = "{" + folder + "}/" + base  # absolute, inside the harness's folder
        return Mutation("request.path", _show(base), ((fieldname, base),))
    return fam


def _dataset_contents(rng: random.Random, valid: dict[str, Any], lim: FuzzLimits
                      ) -> tuple[bytes, str, str]:
    """Episode-file bytes, what is wrong with them, and an episode id to ask for."""
    ep_id = _first_episode_id(valid) or "x"
    cases: list[tuple[str, Callable[[], Any]]] = [
        ("a JSON list", lambda: [valid]), ("a number", lambda: 5),
        ("a string", lambda: "dataset"), ("null", lambda: None), ("empty object", dict),
        ("format only", lambda: {"format": valid.get("format")}),
        ("worlds not a list", lambda: {**valid, "worlds": 5}),
        ("groups of numbers", lambda: {**valid, "groups": [1, 2]}),
        ("episode missing keys", lambda: _with_episode(valid, lambda e: {"episode_id": ep_id})),
        ("NaN start", lambda: _with_episode(valid, lambda e: {**e, "start_xyz": [NAN] * 3})),
        ("inf yaw", lambda: _with_episode(valid, lambda e: {**e, "start_yaw": INF})),
        ("2-element start", lambda: _with_episode(valid, lambda e: {**e, "start_xyz": [0, 0]})),
        ("start 1e5 m away", lambda: _with_episode(
            valid, lambda e: {**e, "start_xyz": [1e5, 1e5, 0.0]})),
        ("floor 99", lambda: _with_episode(valid, lambda e: {**e, "floor": 99})),
        ("floor as text", lambda: _with_episode(valid, lambda e: {**e, "floor": "one"})),
        ("huge floor", lambda: _with_episode(valid, lambda e: {**e, "floor": 10**30})),
        ("unknown scene", lambda: _with_episode(valid, lambda e: {**e, "scene": "nowhere"})),
        ("world seed 10**40", lambda: {**valid, "worlds": [
            {**w, "seed": 10**40} for w in valid.get("worlds", [])]}),
        ("world hash changed", lambda: {**valid, "worlds": [
            {**w, "content_hash": "0"} for w in valid.get("worlds", [])]}),
        ("start_xyz a dict", lambda: _with_episode(valid, lambda e: {**e, "start_xyz": {}})),
    ]
    raw_cases: list[tuple[str, bytes]] = [
        ("not JSON", b"{not json"), ("empty file", b""),
        ("invalid UTF-8", b"\xff\xfe\xfa{}"),
        ("deep nesting", b"[" * min(100_000, lim.max_bytes)),
        ("UTF-8 BOM", b"\xef\xbb\xbf" + json.dumps(valid, allow_nan=True).encode()),
        ("megabytes of spaces", b" " * (lim.max_bytes // 2) + b"{}"),
        ("huge integer", b'{"seed": ' + b"9" * min(100_000, lim.max_bytes // 2) + b"}"),
    ]
    if rng.random() < 0.3:
        what, raw = rng.choice(raw_cases)
        return raw, what, ep_id
    what, make = rng.choice(cases)
    return json.dumps(make(), allow_nan=True).encode(), what, ep_id


def _first_episode_id(valid: dict[str, Any]) -> str | None:
    for g in valid.get("groups", []):
        for e in g.get("episodes", []):
            return str(e.get("episode_id"))
    return None


def _with_episode(valid: dict[str, Any], change: Callable[[dict[str, Any]], Any]
                  ) -> dict[str, Any]:
    out = copy.deepcopy(valid)
    for g in out.get("groups", []):
        if g.get("episodes"):
            g["episodes"][0] = change(g["episodes"][0])
            break
    return out


def _reset_families(valid_dataset: dict[str, Any]) -> list[Family]:
    def episode_file(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        content, what, ep_id = _dataset_contents(rng, valid_dataset, lim)
        name = f"episodes_{zlib.crc32(content):08x}.json"
        ep = ep_id if rng.random() < 0.8 else _bad_string(rng, lim)
        return Mutation("reset.episode_file", what,
                        (("episode_file", "{episodes}/" + name), ("episode_id", ep),
                         ("keep_pose", False)),
                        (FileRef("episodes", name, content),))

    def episode_path(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        path = rng.choice(_PATHS) or "/"
        return Mutation("reset.episode_path", _show(path),
                        (("episode_file", path), ("episode_id", _bad_string(rng, lim)),
                         ("keep_pose", False)))

    def floor(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        v = rng.choice((-1, 1, 2, 16, 17, -(2**31), 2**31 - 1))
        return Mutation("reset.floor", f"floor {v}", (("floor", v), ("keep_pose", False),
                                                      ("episode_file", "")))

    def start(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        (x, y, _), what = _positions(rng)
        yaw = rng.choice((0.0, NAN, INF, 1e300, -1e300, 7.0))
        return Mutation("reset.start", f"{what}, yaw {yaw:g}",
                        (("use_start", True), ("start_x", x), ("start_y", y),
                         ("start_yaw", yaw), ("keep_pose", False), ("episode_file", "")))

    def start_inside(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        # Finite starts in the flat: walls, furniture, outside every room.
        x, y = rng.uniform(-2.0, 14.0), rng.uniform(-2.0, 12.0)
        return Mutation("reset.start_in_world", f"({x:.2f}, {y:.2f})",
                        (("use_start", True), ("start_x", x), ("start_y", y),
                         ("start_yaw", rng.uniform(-10.0, 10.0)), ("keep_pose", False),
                         ("episode_file", "")))

    def keep(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
        return Mutation("reset.keep_pose", "keep_pose with junk in the other fields",
                        (("keep_pose", True), ("episode_file", _bad_string(rng, lim)),
                         ("start_x", NAN), ("floor", -1)))
    return [episode_file, episode_file, episode_file, episode_path, floor, start,
            start_inside, keep]


_MAP_FILES: tuple[tuple[str, bytes], ...] = (
    ("not YAML", b"image: [unclosed"), ("a YAML list", b"- 1\n- 2\n"),
    ("image outside", b"image: /etc/passwd\nresolution: 0.05\norigin: [0, 0, 0]\n"),
    ("image ../", b"image: ../../x.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n"),
    ("negative resolution", b"image: m.pgm\nresolution: -1\norigin: [0, 0, 0]\n"),
    ("NaN origin", b"image: m.pgm\nresolution: 0.05\norigin: [.nan, 0, 0]\n"),
    ("tiny resolution", b"image: m.pgm\nresolution: 1e-30\norigin: [0, 0, 0]\n"),
    ("alias bomb", b"a: &a [1, 1, 1, 1, 1, 1]\nb: &b [*a, *a, *a, *a, *a, *a]\n"
     b"c: &c [*b, *b, *b, *b, *b, *b]\nd: &d [*c, *c, *c, *c, *c, *c]\nimage: *d\n"),
    ("huge integer", b"image: m.pgm\nresolution: " + b"9" * 10_000 + b"\norigin: [0,0,0]\n"),
)
_PGMS: tuple[tuple[str, bytes], ...] = (
    ("huge PGM header", b"P5\n100000 100000\n255\n" + b"\x00" * 64),
    ("truncated PGM", b"P5\n64 64\n255\n" + b"\x00" * 10),
    ("PGM maxval 0", b"P5\n4 4\n0\n" + b"\x00" * 16), ("PGM 16-bit", b"P5\n4 4\n65535\n"),
    ("not an image", b"\x89PNG\r\n\x1a\n" + b"\x00" * 30), ("empty image", b""),
)


def _map_file_family(rng: random.Random, s: Any, lim: FuzzLimits) -> Mutation:
    stem = f"fuzz_{rng.randrange(10**6):06d}"
    if rng.random() < 0.5:
        what, content = rng.choice(_MAP_FILES)
        files = [FileRef("maps", f"{stem}.yaml", content)]
    else:
        what, image = rng.choice(_PGMS)
        files = [FileRef("maps", f"{stem}.yaml", (f"image: {stem}.pgm\nresolution: 0.05\n"
                                                  "origin: [0, 0, 0]\n").encode()),
                 FileRef("maps", f"{stem}.pgm", image)]
    path = stem if rng.random() < 0.5 else "{maps}/" + stem + ".yaml"
    return Mutation("map_file.content", what, (("path", path),), tuple(files))


# -- the registry -----------------------------------------------------------------------
@dataclass
class Interfaces:
    """Mutation families per type name (``pkg/msg/Name``, ``pkg/srv/Name_Request``).

    ``valid_dataset`` is the dict of a valid episode file (sim/reset's files mutate it).
    """

    valid_dataset: dict[str, Any] = field(default_factory=dict)

    def families(self, type_name: str) -> list[Family]:
        """The hand-written families of a type (the generic one is always added)."""
        req: dict[str, list[Family]] = {
            "oval_interfaces/srv/ExecuteAction_Request": [_action_code_family],
            "oval_interfaces/srv/SimReset_Request": _reset_families(self.valid_dataset),
            "oval_interfaces/srv/EvaluateStop_Request": [
                _string_field_family("category", "request.category")],
            "std_srvs/srv/Trigger_Request": [],
            "oval_interfaces/srv/MapFile_Request": [
                _path_family("path", "maps"), _path_family("path", "maps"), _map_file_family],
            "oval_interfaces/srv/MemoryStore_Request": [
                _string_field_family("scene_key", "request.scene_key")],
            "oval_interfaces/srv/QueryMemory_Request": [
                _string_field_family("goal", "request.goal"),
                _string_list_family("synonyms", "request.synonyms"),
                _position_request_family],
            "oval_interfaces/srv/RemoveMemoryEntry_Request": [_id_family],
            "oval_interfaces/srv/RejectMemoryEntry_Request": [
                _id_family, _string_field_family("goal", "request.goal"),
                _string_list_family("synonyms", "request.synonyms")],
            "oval_interfaces/srv/RequestGoal_Request": [
                _string_field_family("goal", "request.goal"),
                _string_list_family("synonyms", "request.synonyms"),
                _string_field_family("group", "request.group")],
            "oval_interfaces/action/FindObject_Goal": [
                _string_field_family("goal", "request.goal"),
                _string_list_family("synonyms", "request.synonyms"),
                _string_field_family("group", "request.group")],
        }
        msgs: dict[str, list[Family]] = {
            "sensor_msgs/msg/Image": _image_families(),
            "sensor_msgs/msg/CameraInfo": _camera_info_families(),
            "geometry_msgs/msg/PoseStamped": _pose_stamped_families(),
            "oval_interfaces/msg/Detections": _detections_families(),
            "oval_interfaces/msg/SegmentationClasses": _classes_families(),
            "nav_msgs/msg/OccupancyGrid": _grid_families(),
            "oval_interfaces/msg/FrontierArray": _frontier_families(),
            "oval_interfaces/msg/MemoryEntryArray": _entry_families(),
            "nav_msgs/msg/Odometry": _odometry_families(),
            "geometry_msgs/msg/Twist": _twist_families(),
        }
        if type_name in req:
            return req[type_name]
        if type_name in msgs:
            return msgs[type_name]
        raise KeyError(f"no fuzz families for {type_name!r}")


def type_name_of(sample: Any) -> str:
    """``pkg/msg/Name`` (or ``pkg/srv/Name_Request``) of a rosidl message instance."""
    cls = type(sample)
    parts = cls.__module__.split(".")  # e.g. sensor_msgs.msg._image
    return f"{parts[0]}/{parts[1]}/{cls.__name__}"


class Fuzzer:
    """Streams of malformed inputs, reproducible per (seed, interface name)."""

    def __init__(self, seed: int, limits: FuzzLimits | None = None,
                 valid_dataset: dict[str, Any] | None = None) -> None:
        self.seed = seed
        self.limits = limits or FuzzLimits()
        self.registry = Interfaces(valid_dataset or {})

    def rng_for(self, name: str) -> random.Random:
        """The random stream of one interface (independent of the others' order)."""
        return random.Random((self.seed << 32) ^ zlib.crc32(name.encode()))

    def stream(self, name: str, sample: Any, frame: bool = False) -> Iterator[Mutation]:
        """Endless mutations of ``sample`` for the interface ``name``; with ``frame`` the
        sample is one stream of a synchronised frame, and whole-frame stamp mutations
        (scope "frame") are mixed in."""
        rng = self.rng_for(name)
        families = list(self.registry.families(type_name_of(sample)))
        if frame:
            families += [_frame_stamp, _frame_stamp]
        while True:
            roll = rng.random()
            if not families or roll < 0.15:
                yield generic(rng, sample, self.limits)
            elif roll < 0.25:
                parts = [rng.choice(families)(rng, sample, self.limits)
                         for _ in range(rng.randint(2, 3))]
                yield Mutation("combo", " + ".join(p.family for p in parts),
                               tuple(a for p in parts for a in p.assignments),
                               tuple(f for p in parts for f in p.files))
            else:
                yield rng.choice(families)(rng, sample, self.limits)

    def mutations(self, name: str, sample: Any, count: int) -> list[Mutation]:
        """The first ``count`` mutations of :meth:`stream`."""
        out: list[Mutation] = []
        for mutation in self.stream(name, sample):
            if len(out) == count:
                break
            out.append(mutation)
        return out
