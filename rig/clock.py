"""The HAL's sense of time: one interface, two clocks, so the same cycle code runs paced or in lockstep.

`LockstepClock` is for the simulated rig: the cycle time is k·period exactly, nothing sleeps, and the
frame deadline is only a safety bound (lockstep_timeout_s) because the simulated nodes answer as fast as
they can. `PacedLockstepClock` is the same lockstep held back to the wall clock (`rig run --pace`): the
same run, bit for bit, at the real rig's speed, for a person watching it live.
`WallClock` is for the real rig: period starts are fixed on a monotonic grid at rate_hz; the clock
sleeps to spin_s before the start and spins the rest (time.sleep wakes late by tens of µs), and the frames
of a cycle get deadline_fraction of the period after the SYNC is sent (never past the next period start).
A cycle that begins so late that this window has passed at its period start is an overrun.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol

from rig.config.bus import TimingConfig


class Clock(Protocol):
    period: float
    late: float  # s the last cycle began after its slot (0 for a clock that does not pace)

    def start(self) -> None:
        """Put cycle 0 at now (called by the HAL on activate)."""

    def begin(self, k: int) -> float:
        """Wait for cycle k's period start if the clock paces; return the cycle's time t in s since start."""

    def deadline(self) -> float:
        """Called right after the SYNC is sent: time.monotonic() by which this cycle's frames must be in."""

    @property
    def overruns(self) -> int:
        """Cycles that began too late to leave their frames the window (wall clock)."""


class LockstepClock:
    """t = k·period; no sleeping; the deadline is a wall-time bound on waiting for the simulation."""

    late = 0.0  # a lockstep cycle is never late
    drains_late = True  # past deadline(), the HAL still takes the frames already queued (rig.hal.driver)

    def __init__(self, timing: TimingConfig) -> None:
        self.period = timing.period
        self._timeout = timing.lockstep_timeout_s

    def start(self) -> None:
        pass

    def begin(self, k: int) -> float:
        return k * self.period

    def deadline(self) -> float:
        return time.monotonic() + self._timeout

    @property
    def overruns(self) -> int:
        return 0


class PacedLockstepClock(LockstepClock):
    """Lockstep (t = k·period, every frame awaited, nothing ever late) that does not run ahead of the wall
    clock: cycle k begins no earlier than k·period after start. Only when a run starts changes, never its
    numbers: a cycle that is behind its slot is not an overrun, and no cycle is skipped to catch up."""

    def __init__(self, timing: TimingConfig, *, now: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        super().__init__(timing)
        self._now, self._sleep = now, sleep
        self._origin: float | None = None

    def start(self) -> None:
        self._origin = self._now()

    def begin(self, k: int) -> float:
        if self._origin is None:
            self.start()
        assert self._origin is not None
        ahead = self._origin + k * self.period - self._now()
        if ahead > 0:
            self._sleep(ahead)
        return k * self.period


class WallClock:
    """Paced at rate_hz on a grid of period starts. A cycle that begins later than its start plus the frame
    window is counted as an overrun and the grid is moved to it (no burst of back-to-back cycles to catch
    up): otherwise its deadline would already have passed and its frames would all read as missing, a
    blind cycle that neither the overrun nor the missing-frame check would see.

    `now` and `sleep` are time.monotonic and time.sleep; the tests pass a fake pair.
    """

    def __init__(self, timing: TimingConfig, *, now: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        self.period = timing.period
        self._now, self._sleep = now, sleep
        self._spin = timing.spin_s
        self._window = timing.deadline_fraction * timing.period
        self._origin: float | None = None  # t = 0
        self._grid = 0.0  # monotonic time of cycle 0 on the current grid
        self._start = 0.0
        self._overruns = 0
        self.late = 0.0

    def start(self) -> None:
        self._origin = self._grid = self._now()

    def begin(self, k: int) -> float:
        if self._origin is None:
            self.start()
        assert self._origin is not None
        now_ = self._now
        target = scheduled = self._grid + k * self.period
        now = now_()
        if now > target + self._window:
            self._overruns += 1
            self._grid = now - k * self.period
            target = now
        elif target - now > self._spin:
            self._sleep(target - now - self._spin)
        while (now := now_()) < target:
            pass
        self.late = now - scheduled  # s after its slot on the grid the cycle really began
        self._start = target
        return target - self._origin

    def deadline(self) -> float:
        # The window starts at the send, which may be up to a window after the period start: bounded by
        # the next period start, so a late (not overrun) cycle never eats into the next one.
        return min(self._now() + self._window, self._start + self.period)

    @property
    def overruns(self) -> int:
        return self._overruns
