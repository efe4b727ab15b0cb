"""Approximate-time synchronisation of several streams to a pivot stream (no ROS).

Items arrive per stream keyed by their stamp in integer nanoseconds. One stream is the
pivot (a camera's depth image: its stamp is the frame's identity everywhere); each other
stream is matched to a pivot item by the NEAREST stamp within that stream's slop (slop 0:
the same stamp, exact matching). Each stream is assumed to arrive in stamp order.

A pivot's set is emitted as soon as it is determined: every other stream has a match within
its slop and either an item at exactly the pivot's stamp or one at or after it (in order, no
nearer one can come). A pivot that can never match (a stream went past it by more than the
slop without a match) is discarded. The pending window decides the rest: beyond
``max_pending`` waiting pivots, or (with ``max_age``) for a pivot older than the newest
stamp seen by more than that, the oldest is emitted with the nearest matches it has, or
discarded when a stream has none. Sets come out in pivot order, each item in one set only;
at most ``max_buffered`` items per other stream are kept. Discards (pivots that never formed
a set, items that came after the set they could have joined) are counted and reported to
``on_discard``; other items that no pivot wanted are forgotten silently.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

NS = 1_000_000_000


class StampSynchronizer:
    """Collects items of ``streams`` and returns each set matched to a pivot item once."""

    # Set by reset(): -1 = none yet (stamps are >= 0).
    _consumed: dict[str, int]  # per other stream, the stamp of its newest item in a set
    _newest_done: int  # pivot stamp of the newest set
    _newest_pivot: int
    _newest_seen: int  # on any stream: the window's "now" for max_age

    def __init__(self, streams: tuple[str, ...], max_pending: int = 10,
                 on_discard: Callable[[str], None] | None = None, *,
                 pivot: str | None = None, slop: float | Mapping[str, float] = 0.0,
                 max_buffered: int | None = None, max_age: float | None = None) -> None:
        """``pivot`` defaults to the first stream; ``slop`` (s) is one value for every other
        stream or one per stream (unnamed ones exact); ``max_buffered`` defaults to
        ``max_pending``; ``max_age`` (s) None: no age bound."""
        if not streams or max_pending < 1 or len(set(streams)) != len(streams):
            raise ValueError("need distinct streams and max_pending >= 1")
        self.streams = streams
        self.pivot = streams[0] if pivot is None else pivot
        if self.pivot not in streams:
            raise ValueError(f"pivot {self.pivot!r} is not one of the streams")
        self.others = tuple(s for s in streams if s != self.pivot)
        slops = (dict(slop) if isinstance(slop, Mapping)
                 else dict.fromkeys(self.others, float(slop)))
        if not set(slops) <= set(self.others) or min(slops.values(), default=0.0) < 0.0:
            raise ValueError("slop: seconds >= 0 for streams other than the pivot")
        self._slop = {s: round(slops.get(s, 0.0) * NS) for s in self.others}
        self.max_pending = max_pending
        self.max_buffered = max_pending if max_buffered is None else max_buffered
        if self.max_buffered < 1 or (max_age is not None and not max_age > 0.0):
            raise ValueError("max_buffered must be >= 1 and max_age > 0 s")
        self._max_age = None if max_age is None else round(max_age * NS)
        self.on_discard = on_discard
        self.discarded = 0
        self._pivots: dict[int, Any] = {}
        self._items: dict[str, dict[int, Any]] = {s: {} for s in self.others}
        self.reset()

    def add(self, stream: str, stamp_ns: int, item: Any) -> list[dict[str, Any]]:
        """Add one item; returns the sets (stream -> item, oldest first) it determined."""
        if stream not in self.streams:
            raise KeyError(f"unknown stream {stream!r}")
        if self._stale(stream, stamp_ns):
            self._discard(f"{stream} at {stamp_ns} ns arrived after a newer complete frame")
            return []
        if stream == self.pivot:
            self._pivots[stamp_ns] = item
            self._newest_pivot = max(self._newest_pivot, stamp_ns)
        else:
            self._items[stream][stamp_ns] = item
        self._newest_seen = max(self._newest_seen, stamp_ns)
        sets = self._settle()
        self._trim()
        return sets

    @property
    def newest_complete(self) -> int | None:
        """Pivot stamp (ns) of the newest delivered set; None before the first (or reset)."""
        return self._newest_done if self._newest_done >= 0 else None

    @property
    def newest_seen(self) -> int | None:
        """Newest stamp (ns) taken on any stream; None before the first (or after reset)."""
        return self._newest_seen if self._newest_seen >= 0 else None

    def reset(self) -> None:
        """Forget everything (after a world reset)."""
        self._pivots.clear()
        for items in self._items.values():
            items.clear()
        self._consumed = dict.fromkeys(self.others, -1)
        self._newest_done = self._newest_pivot = self._newest_seen = -1

    # -- matching ------------------------------------------------------------------------
    def _stale(self, stream: str, stamp_ns: int) -> bool:
        """Whether an item can no longer join any set: later pivots are newer than the
        newest delivered one, and an item is in one set only."""
        if stream == self.pivot:
            return stamp_ns <= self._newest_done
        return (stamp_ns <= self._consumed[stream]
                or stamp_ns < self._newest_done + 1 - self._slop[stream])

    def _match(self, pivot_ns: int) -> tuple[dict[str, int] | None, str]:
        """The nearest stamp per other stream (None unless every one has a match) and
        whether the pivot is "complete", "dead" (never can be) or "waiting"."""
        matches: dict[str, int] = {}
        determined = True
        for stream in self.others:
            items, slop = self._items[stream], self._slop[stream]
            near = [t for t in items if abs(t - pivot_ns) <= slop]
            past = any(t >= pivot_ns for t in items)
            if near:  # ties: the earlier item
                best = min(near, key=lambda t: (abs(t - pivot_ns), t))
                matches[stream] = best
                determined = determined and (best == pivot_ns or past)
            elif past:  # every later item is beyond the slop
                return None, "dead"
            else:
                determined = False
        complete = len(matches) == len(self.others)
        return (matches if complete else None), ("complete" if complete and determined
                                                 else "waiting")

    def _settle(self) -> list[dict[str, Any]]:
        """Emit or discard pivots, oldest first, while the oldest is decided."""
        sets: list[dict[str, Any]] = []
        while self._pivots:
            pivot_ns = min(self._pivots)
            forced = len(self._pivots) > self.max_pending or (
                self._max_age is not None and self._newest_seen - pivot_ns > self._max_age)
            matches, state = self._match(pivot_ns)
            if matches is not None and (state == "complete" or forced):
                sets.append(self._emit(pivot_ns, matches))
            elif state == "dead" or forced:
                del self._pivots[pivot_ns]
                why = "no item within the slop" if state == "dead" else "the window is full"
                self._discard(f"frame {pivot_ns} ns never completed ({why}; "
                              f"{len(self._pivots)} newer waiting)")
            else:
                break  # in order, no newer pivot is decided before the oldest
        return sets

    def _emit(self, pivot_ns: int, matches: dict[str, int]) -> dict[str, Any]:
        entry = {self.pivot: self._pivots.pop(pivot_ns)}
        for stream, stamp in matches.items():
            items = self._items[stream]
            entry[stream] = items.pop(stamp)
            self._consumed[stream] = stamp
            for older in [t for t in items if t < stamp]:
                del items[older]
        self._newest_done = pivot_ns
        return entry

    def _trim(self) -> None:
        """Forget items no pivot can match: before the oldest waiting (or next) pivot's
        slop window, older than ``max_age``, or beyond ``max_buffered``."""
        floor = min(self._pivots) if self._pivots else max(self._newest_pivot,
                                                            self._newest_done) + 1
        if self._max_age is not None:
            floor = max(floor, self._newest_seen - self._max_age)
        for stream, items in self._items.items():
            low = floor - self._slop[stream]
            for stamp in sorted(items):
                if stamp >= low and len(items) <= self.max_buffered:
                    break
                del items[stamp]

    def _discard(self, why: str) -> None:
        self.discarded += 1
        if self.on_discard is not None:
            self.on_discard(why)
