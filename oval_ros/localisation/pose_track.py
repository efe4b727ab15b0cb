"""The base's and the camera's pose at a depth frame's stamp, from odometry and a localiser.

A camera and an odometry driver never sample at the same instants: the pose of a depth frame
is interpolated between the two odometry samples around its stamp (linear in position,
slerp in orientation, so a heading crossing +-pi takes the short way), never taken from
another instant. A frame newer than the newest odometry waits for odometry to cover it; the
caller may then extrapolate it by at most ``max_extrapolation`` seconds with the last
velocity, and anything further is refused with a reason.

Localisation: odometry gives ``T_odom_base``, smooth but drifting. A localiser (AMCL,
slam_toolbox) publishes ``T_map_base`` at low rate, only when it updates, stamped with the
scan it used. Each such pose, with the odometry interpolated at *its* stamp, gives
``T_map_odom = T_map_base(t) * inv(T_odom_base(t))``, held until the next update:
``T_map_base(q) = T_map_odom * T_odom_base(q)``. A localiser pose newer than the odometry
waits in a small queue until odometry covers it. Without a localiser, ``map`` is ``odom``.

The camera's optical frame is the base composed with the mount of the one robot
description (:meth:`oval_ros.robot.RobotDescription.camera_from_base`).

Stamps are integer nanoseconds (exact: the published pose carries the frame's stamp).
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass
from enum import Enum

import numpy as np

from oval_ros.geometry import FloatArray, make_transform
from oval_ros.robot import RobotDescription

NS = 1_000_000_000
# How far from 1 a quaternion's norm may be (rounding of a float32 driver, a text file).
UNIT_TOLERANCE = 1e-3


def quaternion_matrix(q: FloatArray) -> FloatArray:
    """Unit quaternion (w, x, y, z) -> 3x3 rotation."""
    w, x, y, z = (float(v) for v in q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def slerp(q0: FloatArray, q1: FloatArray, s: float) -> FloatArray:
    """Spherical interpolation from ``q0`` (s = 0) to ``q1`` (s = 1) along the shorter arc;
    ``s`` > 1 continues along the same arc at the same rate (extrapolation)."""
    dot = float(np.dot(q0, q1))
    if dot < 0.0:  # q and -q are one rotation: take the short way round
        q1, dot = -q1, -dot
    angle = math.acos(min(1.0, dot))
    if angle < 1e-9:
        q = q0 + s * (q1 - q0)
    else:
        q = (math.sin((1.0 - s) * angle) * q0 + math.sin(s * angle) * q1) / math.sin(angle)
    result: FloatArray = q / np.linalg.norm(q)
    return result


@dataclass(frozen=True)
class PoseSample:
    """A pose (of ``base_link`` in the odom or map frame) at one stamp.

    Args:
        stamp_ns: the stamp (ns).
        position: (3,) metres.
        quaternion: (4,) w, x, y, z; normalised here, refused when not finite or its norm
            is more than UNIT_TOLERANCE away from 1.
    """

    stamp_ns: int
    position: FloatArray
    quaternion: FloatArray

    def __post_init__(self) -> None:
        p = np.asarray(self.position, dtype=np.float64).reshape(-1)
        q = np.asarray(self.quaternion, dtype=np.float64).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"position must be 3 finite numbers, got {self.position!r}")
        norm = float(np.linalg.norm(q)) if q.shape == (4,) else math.nan
        if not (abs(norm - 1.0) <= UNIT_TOLERANCE):  # NaN fails too
            raise ValueError(f"quaternion norm {norm:g} is not 1")
        if self.stamp_ns < 0:
            raise ValueError(f"stamp {self.stamp_ns} ns is before the epoch")
        object.__setattr__(self, "position", p)
        object.__setattr__(self, "quaternion", q / norm)

    def matrix(self) -> FloatArray:
        """The pose as a 4x4 transform."""
        return make_transform(quaternion_matrix(self.quaternion), self.position)


@dataclass(frozen=True)
class TrackConfig:
    """Limits of the pose track.

    Args:
        capacity: odometry samples kept (the oldest go first).
        max_gap: two consecutive samples farther apart (s) are not interpolated between,
            nor extrapolated from: odometry was lost in between.
        max_extrapolation: the furthest a stamp beyond the newest sample is extrapolated (s).
        max_backwards: a sample older than the newest by more (s) means the source's time
            began again (a restarted driver or simulator): the history is cleared.
        pending_corrections: localiser poses waiting for odometry to cover their stamp.
    """

    capacity: int = 500
    max_gap: float = 0.5
    max_extrapolation: float = 0.05
    max_backwards: float = 1.0
    pending_corrections: int = 10

    def __post_init__(self) -> None:
        if self.capacity < 2 or self.pending_corrections < 1:
            raise ValueError("need capacity >= 2 and pending_corrections >= 1")
        if not (self.max_gap > 0.0 and self.max_backwards > 0.0
                and 0.0 <= self.max_extrapolation <= self.max_gap):
            raise ValueError("need max_gap > 0, max_backwards > 0 and "
                             "0 <= max_extrapolation <= max_gap (s)")


class Insert(Enum):
    """What became of an odometry sample."""

    ADDED = "added"
    REORDERED = "reordered"  # older than the newest: put in its place (best-effort transport)
    RESTARTED = "restarted"  # far older than the newest: time began again, history cleared
    DUPLICATE = "duplicate"  # refused: a sample with this stamp is kept already
    TOO_OLD = "too_old"  # refused: older than every sample kept

    @property
    def accepted(self) -> bool:
        """Whether the sample is now in the buffer."""
        return self in (Insert.ADDED, Insert.REORDERED, Insert.RESTARTED)


class Status(Enum):
    """The answer to a pose lookup."""

    INTERPOLATED = "interpolated"  # at a sample or between two
    EXTRAPOLATED = "extrapolated"  # beyond the newest sample, within max_extrapolation
    WAIT = "wait"  # beyond the newest sample: odometry may still cover it
    NO_ODOMETRY = "no_odometry"
    NO_LOCALISATION = "no_localisation"
    TOO_OLD = "too_old"
    GAP = "odometry_gap"
    TOO_FAR_AHEAD = "too_far_ahead"


@dataclass(frozen=True)
class Lookup:
    """A pose at a stamp, or why there is none.

    ``base``: ``T_frame_base`` (4x4); ``camera``: ``T_frame_optical``, set by
    :meth:`PoseTracker.lookup` only; ``ahead``: seconds past the newest odometry sample."""

    status: Status
    reason: str = ""
    base: FloatArray | None = None
    camera: FloatArray | None = None
    ahead: float = 0.0

    @property
    def ok(self) -> bool:
        """Whether a pose was found."""
        return self.status in (Status.INTERPOLATED, Status.EXTRAPOLATED)


def _s(stamp_ns: int) -> str:
    return f"{stamp_ns / NS:.3f} s"


def _between(a: PoseSample, b: PoseSample, stamp_ns: int) -> FloatArray:
    """The pose at ``stamp_ns`` on the motion from ``a`` to ``b`` (beyond ``b``: continued)."""
    s = (stamp_ns - a.stamp_ns) / (b.stamp_ns - a.stamp_ns)
    position = a.position + s * (b.position - a.position)
    return make_transform(quaternion_matrix(slerp(a.quaternion, b.quaternion, s)), position)


class PoseBuffer:
    """A bounded, time-ordered buffer of poses answering "where at stamp t"."""

    def __init__(self, config: TrackConfig) -> None:
        self._stamps: list[int] = []
        self._samples: list[PoseSample] = []
        self.reconfigure(config)

    def reconfigure(self, config: TrackConfig) -> None:
        """New limits, from the next sample or lookup (a smaller capacity trims at the next
        sample)."""
        self.config = config
        self._gap_ns = round(config.max_gap * NS)
        self._backwards_ns = round(config.max_backwards * NS)
        self._extrapolation_ns = round(config.max_extrapolation * NS)

    def __len__(self) -> int:
        return len(self._samples)

    @property
    def newest_ns(self) -> int | None:
        """The newest sample's stamp, if any."""
        return self._stamps[-1] if self._stamps else None

    def clear(self) -> None:
        """Forget every sample."""
        self._stamps.clear()
        self._samples.clear()

    def add(self, sample: PoseSample) -> Insert:
        """Keep ``sample`` in stamp order; the oldest goes when the buffer is full."""
        stamp = sample.stamp_ns
        insert = Insert.ADDED
        if self._stamps and stamp <= self._stamps[-1]:
            if stamp < self._stamps[-1] - self._backwards_ns:
                self.clear()
                insert = Insert.RESTARTED
            elif stamp < self._stamps[0]:
                return Insert.TOO_OLD
            else:
                insert = Insert.REORDERED
        i = bisect.bisect_left(self._stamps, stamp)
        if i < len(self._stamps) and self._stamps[i] == stamp:
            return Insert.DUPLICATE
        self._stamps.insert(i, stamp)
        self._samples.insert(i, sample)
        if len(self._samples) > self.config.capacity:
            del self._stamps[0], self._samples[0]
        return insert

    def lookup(self, stamp_ns: int, extrapolate: bool = False) -> Lookup:
        """The pose at ``stamp_ns``: interpolated between the samples around it; beyond
        the newest, WAIT unless ``extrapolate``, then extrapolated with the last velocity
        (held when that is unknown) up to max_extrapolation, refused further."""
        if not self._samples:
            return Lookup(Status.NO_ODOMETRY, "no odometry received yet")
        if stamp_ns < self._stamps[0]:
            return Lookup(Status.TOO_OLD, f"stamp {_s(stamp_ns)} is older than the oldest "
                          f"odometry kept ({_s(self._stamps[0])})")
        newest = self._samples[-1]
        if stamp_ns <= newest.stamp_ns:
            i = bisect.bisect_left(self._stamps, stamp_ns)
            if self._stamps[i] == stamp_ns:
                return Lookup(Status.INTERPOLATED, base=self._samples[i].matrix())
            a, b = self._samples[i - 1], self._samples[i]
            if b.stamp_ns - a.stamp_ns > self._gap_ns:
                return Lookup(Status.GAP, f"stamp {_s(stamp_ns)} falls in a "
                              f"{(b.stamp_ns - a.stamp_ns) / NS:.3f} s gap of the odometry "
                              f"(max_gap {self.config.max_gap:g} s)")
            return Lookup(Status.INTERPOLATED, base=_between(a, b, stamp_ns))
        ahead_ns = stamp_ns - newest.stamp_ns
        ahead = ahead_ns / NS
        if not extrapolate:
            return Lookup(Status.WAIT, f"stamp {_s(stamp_ns)} is {ahead:.3f} s newer than "
                          "the newest odometry", ahead=ahead)
        if ahead_ns > self._extrapolation_ns:
            return Lookup(Status.TOO_FAR_AHEAD, f"stamp {_s(stamp_ns)} is {ahead:.3f} s "
                          "newer than the newest odometry, beyond max_extrapolation "
                          f"{self.config.max_extrapolation:g} s", ahead=ahead)
        if len(self._samples) >= 2 and newest.stamp_ns - self._stamps[-2] <= self._gap_ns:
            base = _between(self._samples[-2], newest, stamp_ns)
        else:  # a single sample, or one after a gap: no velocity to trust, hold the pose
            base = newest.matrix()
        return Lookup(Status.EXTRAPOLATED, base=base, ahead=ahead)


class PoseTracker:
    """Base and camera poses in ``map`` at any stamp the odometry covers.

    ``localisation`` false: ``map`` is the odometry frame. True: nothing is answered until
    a localiser pose (:meth:`add_localisation`) has been matched to odometry at its stamp.
    """

    def __init__(self, config: TrackConfig, robot: RobotDescription,
                 localisation: bool) -> None:
        self.config = config
        self.robot = robot
        self.localisation = localisation
        self.odometry = PoseBuffer(config)
        self._map_from_odom: FloatArray | None = None if localisation else np.eye(4)
        self._correction_ns: int | None = None
        self._pending: list[PoseSample] = []
        self._backwards_ns = round(config.max_backwards * NS)
        self.corrections = 0

    def reconfigure(self, config: TrackConfig) -> None:
        """New limits for the odometry and the waiting corrections, from the next input."""
        self.config = config
        self.odometry.reconfigure(config)
        self._backwards_ns = round(config.max_backwards * NS)

    @property
    def map_from_odom(self) -> FloatArray | None:
        """``T_map_odom`` in use (identity without a localiser; None before the first)."""
        return self._map_from_odom

    @property
    def pending(self) -> int:
        """Localiser poses waiting for odometry."""
        return len(self._pending)

    def add_odometry(self, sample: PoseSample) -> tuple[Insert, list[str]]:
        """Add an odometry sample (``T_odom_base``); returns what became of it and why
        each waiting localiser pose it resolved was refused."""
        insert = self.odometry.add(sample)
        if insert is Insert.RESTARTED and self.localisation:
            # The driver began again: its odom frame may have, too. Wait for a new fix.
            self._map_from_odom, self._correction_ns = None, None
        return insert, (self._resolve() if insert.accepted else [])

    def add_localisation(self, sample: PoseSample) -> list[str]:
        """Add a localiser pose (``T_map_base`` at its stamp); it corrects the odometry as
        soon as odometry covers its stamp. Returns why poses were refused (this one, one
        it displaced from the full queue, or waiting ones it resolved); [] otherwise."""
        if not self.localisation:
            return ["source is odometry only: localiser poses are not used"]
        last = self._correction_ns
        if last is not None and sample.stamp_ns <= last:
            if sample.stamp_ns >= last - self._backwards_ns:
                return [f"map pose at {_s(sample.stamp_ns)} is not newer than the correction "
                        f"in use ({_s(last)})"]
            self._map_from_odom, self._correction_ns = None, None  # the localiser restarted
        refused: list[str] = []
        if any(p.stamp_ns == sample.stamp_ns for p in self._pending):
            return [f"map pose at {_s(sample.stamp_ns)} is waiting already"]
        bisect.insort(self._pending, sample, key=lambda p: p.stamp_ns)
        if len(self._pending) > self.config.pending_corrections:
            dropped = self._pending.pop(0)
            refused.append(f"map pose at {_s(dropped.stamp_ns)} dropped: "
                           f"{self.config.pending_corrections} poses wait for odometry")
        return refused + self._resolve()

    def _resolve(self) -> list[str]:
        refused: list[str] = []
        waiting: deque[PoseSample] = deque()
        for fix in self._pending:
            odom = self.odometry.lookup(fix.stamp_ns)
            if odom.status is Status.WAIT:
                waiting.append(fix)
                continue
            if not odom.ok:
                refused.append(f"map pose at {_s(fix.stamp_ns)}: {odom.reason}")
                continue
            if self._correction_ns is not None and fix.stamp_ns <= self._correction_ns:
                refused.append(f"map pose at {_s(fix.stamp_ns)} superseded by a newer one")
                continue
            assert odom.base is not None
            self._map_from_odom = fix.matrix() @ np.linalg.inv(odom.base)
            self._correction_ns = fix.stamp_ns
            self.corrections += 1
        self._pending = list(waiting)
        return refused

    def lookup(self, stamp_ns: int, extrapolate: bool = False) -> Lookup:
        """``T_map_base`` and ``T_map_optical`` at ``stamp_ns`` (see :meth:`PoseBuffer.lookup`)."""
        if self._map_from_odom is None:
            return Lookup(Status.NO_LOCALISATION, "no localiser pose matched to odometry yet")
        odom = self.odometry.lookup(stamp_ns, extrapolate)
        if not odom.ok:
            return odom
        assert odom.base is not None
        base = self._map_from_odom @ odom.base
        return Lookup(odom.status, odom.reason, base, self.robot.camera_from_base(base),
                      odom.ahead)
