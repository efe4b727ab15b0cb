"""The simulator as a velocity-driven base (cmd_vel mode), without ROS.

A unicycle (forward speed v along the heading, yaw rate w) integrated at a fixed physics rate
with the simulator's own collision model (:meth:`Simulator.move`, which shares
:meth:`Simulator.first_blocked` with the discrete MOVE_FORWARD): the robot stops at the last
collision-free point in front of an obstacle and never passes through it. Like a real
driver, commands are clamped to the speed limits and a command older than ``cmd_timeout``
counts as zero (the watchdog that stops a robot whose controller died).

Odometry equals the simulator's map pose exactly unless ``odom_noise`` is set; then each
tick's travelled distance and turn are scaled by seeded Gaussian factors and integrated, so
the odom pose drifts from the map pose like a wheel-odometry estimate.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from oval_ros.geometry import wrap_angle
from sim_bridge.simulator import Pose, Simulator

# A wall-clock stall (a world being loaded, a slow frame) longer than this is not replayed:
# the backlog is dropped, so sim time falls behind instead of the robot jumping ahead.
MAX_BACKLOG_S = 0.25


@dataclass(frozen=True)
class DriveConfig:
    """Rates in Hz, speeds in m/s and rad/s, times in seconds."""

    rate: float = 50.0
    max_linear: float = 0.5
    max_angular: float = 1.5
    cmd_timeout: float = 0.5
    odom_noise: float = 0.0
    odom_seed: int = 0

    def __post_init__(self) -> None:
        if not 1.0 <= self.rate <= 1000.0:
            raise ValueError(f"physics rate {self.rate} Hz outside 1..1000")
        if not (self.max_linear >= 0.0 and self.max_angular >= 0.0):
            raise ValueError("max_linear and max_angular must be >= 0")
        if not self.cmd_timeout > 0.0:
            raise ValueError("cmd_timeout must be > 0")
        if not 0.0 <= self.odom_noise <= 1.0:
            raise ValueError(f"odom_noise {self.odom_noise} outside 0..1")

    @property
    def period_ns(self) -> int:
        """One physics tick in integer nanoseconds (the unit of sim time in this mode)."""
        return round(1e9 / self.rate)

    @property
    def dt(self) -> float:
        """One physics tick in seconds, exactly the sim time a tick advances."""
        return self.period_ns * 1e-9


@dataclass(frozen=True)
class TickResult:
    """What one physics tick did: achieved velocities and contact state."""

    linear: float
    angular: float
    blocked: bool
    new_contact: bool


def unicycle_step(yaw: float, v: float, w: float, dt: float) -> tuple[float, float, float]:
    """Exact unicycle motion over ``dt`` at constant (v, w): (dx, dy, dyaw), map frame.

    The arc's end is reached by the chord of length 2 v/w sin(w dt / 2) along the mid-arc
    heading yaw + w dt / 2 (v dt straight ahead when w = 0).
    """
    dyaw = w * dt
    half = 0.5 * dyaw
    chord = v * dt if abs(half) < 1e-12 else 2.0 * v / w * math.sin(half)
    heading = yaw + half
    return chord * math.cos(heading), chord * math.sin(heading), dyaw


class OdomEstimate:
    """Odometry pose: the map pose itself without noise, else a drifting integration."""

    def __init__(self, noise: float, seed: int) -> None:
        self.noise = noise
        self._rng = np.random.default_rng(seed)
        self.x = self.y = self.yaw = 0.0

    def reset(self, pose: Pose) -> None:
        """Restart at ``pose``: the odom frame coincides with the map frame at every reset."""
        self.x, self.y, self.yaw = pose.x, pose.y, pose.yaw

    def update(self, pose: Pose, distance: float, dyaw: float) -> None:
        """Follow a tick that moved ``distance`` (signed, m) and turned ``dyaw`` to ``pose``."""
        if self.noise == 0.0:
            self.x, self.y, self.yaw = pose.x, pose.y, pose.yaw
            return
        ks, ky = 1.0 + self.noise * self._rng.standard_normal(2)
        ds, dth = distance * float(ks), dyaw * float(ky)
        heading = self.yaw + 0.5 * dth
        self.x += ds * math.cos(heading)
        self.y += ds * math.sin(heading)
        self.yaw = wrap_angle(self.yaw + dth)


class Drive:
    """Velocity commands in, fixed-rate motion of a :class:`Simulator` out.

    ``now`` arguments are one monotonic wall clock in seconds (the watchdog's clock).
    """

    def __init__(self, config: DriveConfig) -> None:
        self.config = config
        self.odom = OdomEstimate(config.odom_noise, config.odom_seed)
        self.contacts = 0
        self._cmd = (0.0, 0.0)
        self._cmd_time: float | None = None
        self._in_contact = False
        self.linear = 0.0
        self.angular = 0.0

    def command(self, linear: float, angular: float, now: float) -> tuple[float, float]:
        """Accept a command (clamped to the limits; returned as applied). A non-finite
        value is refused with ValueError and the previous command stays."""
        if not (math.isfinite(linear) and math.isfinite(angular) and math.isfinite(now)):
            raise ValueError(f"non-finite command (linear={linear}, angular={angular})")
        cfg = self.config
        self._cmd = (min(max(linear, -cfg.max_linear), cfg.max_linear),
                     min(max(angular, -cfg.max_angular), cfg.max_angular))
        self._cmd_time = now
        return self._cmd

    def wanted(self, now: float) -> tuple[float, float]:
        """The command in force at ``now``: zero once it is older than ``cmd_timeout``."""
        if self._cmd_time is None or now - self._cmd_time > self.config.cmd_timeout:
            return 0.0, 0.0
        return self._cmd

    def reset(self, pose: Pose) -> None:
        """Zero the command and the velocity, and restart odometry at ``pose``."""
        self._cmd, self._cmd_time = (0.0, 0.0), None
        self._in_contact = False
        self.linear = self.angular = 0.0
        self.odom.reset(pose)

    def tick(self, sim: Simulator, now: float) -> TickResult:
        """Advance ``sim`` by one physics period under the command in force at ``now``."""
        v, w = self.wanted(now)
        fraction = 1.0
        if v != 0.0 or w != 0.0:
            dx, dy, dyaw = unicycle_step(sim.pose.yaw, v, w, self.config.dt)
            fraction = sim.move(dx, dy, dyaw)
            self.odom.update(sim.pose, math.copysign(math.hypot(dx, dy) * fraction, v), dyaw)
        blocked = fraction < 1.0
        new_contact = blocked and not self._in_contact
        self._in_contact = blocked
        self.contacts += new_contact
        self.linear, self.angular = v * fraction, w
        return TickResult(self.linear, self.angular, blocked, new_contact)


class FixedRateClock:
    """How many fixed physics ticks a monotonic wall clock (integer ns) has made due."""

    def __init__(self, period_ns: int, max_backlog: int) -> None:
        if period_ns <= 0 or max_backlog < 1:
            raise ValueError("need period_ns > 0 and max_backlog >= 1")
        self.period_ns = period_ns
        self.max_backlog = max_backlog
        self.dropped = 0
        self._next: int | None = None

    def restart(self, now_ns: int) -> None:
        """Start counting afresh: the first tick is due one period after ``now_ns``."""
        self._next = now_ns + self.period_ns

    def due(self, now_ns: int) -> int:
        """Ticks due at ``now_ns`` (at most ``max_backlog``; older ones are dropped and
        counted in ``dropped``)."""
        if self._next is None:
            self.restart(now_ns)
            return 0
        if now_ns < self._next:
            return 0
        n = (now_ns - self._next) // self.period_ns + 1
        if n > self.max_backlog:
            self.dropped += n - self.max_backlog
            self._next = now_ns + self.period_ns
            return self.max_backlog
        self._next += n * self.period_ns
        return n


class RateDivider:
    """Publishes a stream at ``period_ns`` of sim time out of a faster tick stream."""

    def __init__(self, period_ns: int) -> None:
        if period_ns <= 0:
            raise ValueError("period_ns must be > 0")
        self.period_ns = period_ns
        self._next: int | None = None

    def due(self, stamp_ns: int) -> bool:
        """Whether a message stamped ``stamp_ns`` is due (then the next one is scheduled)."""
        if self._next is not None and stamp_ns < self._next:
            return False
        # Phase-locked to the schedule unless more than a period behind (after a stall).
        if self._next is None or stamp_ns - self._next >= self.period_ns:
            self._next = stamp_ns + self.period_ns
        else:
            self._next += self.period_ns
        return True


class DelayLine:
    """Items released once a clock (integer ns) reaches their due time, in order: a camera
    whose frames reach the computer some time after capture (a USB camera's transfer).
    At most ``capacity`` wait; one more is refused with OverflowError."""

    def __init__(self, delay_ns: int, capacity: int) -> None:
        if delay_ns < 0 or capacity < 1:
            raise ValueError("need delay_ns >= 0 and capacity >= 1")
        self.delay_ns = delay_ns
        self.capacity = capacity
        self._waiting: deque[tuple[int, Any]] = deque()

    def __len__(self) -> int:
        return len(self._waiting)

    def push(self, captured_ns: int, item: Any) -> None:
        """Queue ``item``, captured at ``captured_ns``, for ``captured_ns + delay_ns``."""
        if len(self._waiting) >= self.capacity:
            raise OverflowError(f"{self.capacity} items already waiting")
        self._waiting.append((captured_ns + self.delay_ns, item))

    def due(self, now_ns: int) -> list[Any]:
        """The items due at ``now_ns``, oldest first (removed from the line)."""
        out = []
        while self._waiting and self._waiting[0][0] <= now_ns:
            out.append(self._waiting.popleft()[1])
        return out
