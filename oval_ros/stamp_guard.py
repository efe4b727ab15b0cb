"""Which frame stamps to believe, in front of a :class:`~oval_ros.sync.StampSynchronizer`.

The synchroniser refuses every stamp at or before its newest complete set. On its own, one
set with a far-future stamp ("stamp poisoning") or a source whose time starts again at zero
(a restarted ``sim_bridge``, a robot booting without a real-time clock) makes it drop every
later frame. The guard adds three rules, checked for each incoming item:

1. **Future stamps are refused.** A stamp more than ``max_future`` seconds ahead of the
   reference clock is refused and counted; the synchroniser never sees it.
2. **A newest set the clock has fallen behind is a restart.** When the synchroniser's
   newest complete stamp is itself more than ``max_future`` ahead of the reference clock,
   that clock went back (the simulator restarted and ``/clock`` began again, the system
   clock was stepped back) or the set was let in while the clock was not known yet: the
   synchroniser is reset.
3. **Time going back far is a restart.** A stamp older than the newest complete one by
   more than ``max_backwards`` seconds means the source's time began again: the
   synchroniser is reset and the stamp accepted. An item older by up to ``max_backwards``
   is a late, reordered one (best effort): it goes on to the synchroniser, which drops it
   as before.

The reference clock is the node's clock, read once per item:

- **Simulator** (``use_sim_time:=true``): the node's clock is ``/clock``. ``sim_bridge``
  publishes ``/clock`` with each frame's stamp just before the frame, so a genuine frame is
  ahead of it by at most one tick (``step_duration``, or a camera period), when the frame
  is taken before that ``/clock`` message. Before the first ``/clock`` the clock reads 0:
  the reference is then unknown, rule 1 is skipped, and rule 2 catches a bad set let in
  meanwhile once ``/clock`` arrives.
- **Real robot** (``use_sim_time`` false): the node's clock is the system clock, which the
  camera and localisation drivers stamp with; across machines it is synchronised (chrony /
  NTP, as tf needs anyway), so genuine frames are ahead by at most latency plus skew.
- **Simulator stamps read without use_sim_time** are far behind the wall clock: rule 1
  cannot refuse a bad one, but rule 3 resets on the next genuine frame, so one bad set
  is integrated instead of every later one being lost. Run against ``sim_bridge`` with
  ``use_sim_time:=true`` to refuse it outright.

``max_future`` must exceed one simulator tick and the clock skew; ``max_backwards`` must
exceed how far out of order one stream's items arrive (a few frame periods), and bounds
how much source time is dropped after a restart too small to detect.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from oval_ros.sync import StampSynchronizer

NS = 1_000_000_000


@dataclass(frozen=True)
class StampGuardConfig:
    """Thresholds of the guard.

    Args:
        max_future: a stamp further ahead of the reference clock is refused (s).
        max_backwards: a stamp further behind the newest complete set is a restart (s).
    """

    max_future: float = 2.0
    max_backwards: float = 1.0

    def __post_init__(self) -> None:
        if not (self.max_future > 0.0 and self.max_backwards > 0.0):
            raise ValueError("max_future and max_backwards must be > 0 s")


def ahead_of_clock(stamp_ns: int, clock_ns: int, max_future_ns: int) -> bool:
    """Rule 1: whether a stamp lies more than ``max_future_ns`` ahead of a known clock
    (``clock_ns`` 0 or less: not known yet, nothing is ahead). Every node's future-stamp
    check is this one."""
    return clock_ns > 0 and stamp_ns > clock_ns + max_future_ns


def _s(stamp_ns: int) -> str:
    return f"{stamp_ns / NS:.3f} s"


class StampGuard:
    """Guards ``sync``: refuses future stamps, resets it when the source's time went back.

    ``on_refuse(why)`` is called for each refused item (count and log it as a drop);
    ``on_restart(message)`` after each reset, with the message
    "time went back from X to Y: resetting the frame synchroniser".
    """

    def __init__(
        self,
        sync: StampSynchronizer,
        config: StampGuardConfig,
        on_refuse: Callable[[str], None] | None = None,
        on_restart: Callable[[str], None] | None = None,
    ) -> None:
        self.sync = sync
        self.config = config
        self.on_refuse = on_refuse
        self.on_restart = on_restart
        self._future_ns = round(config.max_future * NS)
        self._backwards_ns = round(config.max_backwards * NS)
        self.refused = 0
        self.restarts = 0

    def add(self, stream: str, stamp_ns: int, item: Any, clock_ns: int) -> list[dict[str, Any]]:
        """Add one item stamped ``stamp_ns`` when the node's clock reads ``clock_ns``
        (0 or less = not known yet); returns the sets it completes (oldest first)."""
        if stamp_ns < 0:
            self._refuse(f"{stream} stamped {_s(stamp_ns)}, before the epoch")
            return []
        newest = self.sync.newest_complete
        if newest is not None and ahead_of_clock(newest, clock_ns, self._future_ns):
            self._restart(newest, clock_ns, " (the node's clock)")
        if ahead_of_clock(stamp_ns, clock_ns, self._future_ns):
            self._refuse(f"{stream} stamped {_s(stamp_ns)} is more than "
                         f"{self.config.max_future:g} s ahead of the node's clock "
                         f"({_s(clock_ns)})")
            return []
        newest = self.sync.newest_complete
        if newest is not None and stamp_ns < newest - self._backwards_ns:
            self._restart(newest, stamp_ns, "")
        return self.sync.add(stream, stamp_ns, item)

    def reset(self) -> None:
        """Forget everything (after a world reset or a map/memory clear)."""
        self.sync.reset()

    def _refuse(self, why: str) -> None:
        self.refused += 1
        if self.on_refuse is not None:
            self.on_refuse(f"{why}: refused")

    def _restart(self, newest_ns: int, now_ns: int, what: str) -> None:
        self.restarts += 1
        self.sync.reset()
        if self.on_restart is not None:
            self.on_restart(f"time went back from {_s(newest_ns)} to {_s(now_ns)}{what}: "
                            f"resetting the frame synchroniser [{self.restarts} so far]")
