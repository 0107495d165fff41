"""The keyboard jog's motion: a target velocity of q1 from the key state, with a deadman, and the
reference q1d it integrates (the nominal controller's reference while `rig jog` runs by the keys).

A key gives no release event in a terminal: holding it sends repeats. Each press or repeat (`key`, from
the UI's thread) is stamped with the loop's own time when the loop takes it (`advance`); the target is
±speed until DEADMAN_S of loop time has passed without one, then zero. The reference's velocity follows
the target within approach.max_acceleration, so it is zero at most DEADMAN_S + speed / max_acceleration
after the last key; the speed is chosen so that this is STOP_S:

    speed = min(approach.max_velocity, approach.max_acceleration · (STOP_S − DEADMAN_S))

(0.1 rad/s of q1 with the shipped 0.5 rad/s and 2 rad/s²: about 50 mm/s at the tip, 0.5 m out). The
reference stays between the trajectory's start and end marks (and wherever the arm was when the jog
began), braking within max_acceleration to stop on a bound rather than at it.
"""

from __future__ import annotations

import math
import threading

from rig.config import RigConfig
from rig.model.constraint import LineConstraint
from rig.model.rule_pose import pose_at

STOP_S = 0.2  # s of loop time from the last key repeat to a still reference (issue 21 item 4)
DEADMAN_S = 0.15  # s: longer than a terminal's key-repeat gap (~30-50 ms); the rest of STOP_S decelerates


class JogMotion:
    """The target velocity from the keys and the reference q1d it integrates, one `advance` per cycle.

    `q1(t)` is the controller's reference (rig.control.law's `reference.q1`): (q1d, q̇1d, q̈1d) as the last
    `advance` left them. `key` is the only method another thread calls."""

    def __init__(self, q1_from: float, low: float, high: float, *, speed: float, max_acceleration: float,
                 period: float, direction: float = 1.0, deadman_s: float = DEADMAN_S) -> None:
        if not low <= q1_from <= high:
            raise ValueError(f"q1 {q1_from} rad outside the jog's range [{low}, {high}]")
        self.low, self.high = low, high
        self.speed, self.accel, self.period, self.deadman_s = speed, max_acceleration, period, deadman_s
        self._sign = 1.0 if direction >= 0 else -1.0  # q1's sign for "toward the end mark"
        self._lock = threading.Lock()
        self._pressed = 0  # presses and repeats so far (the UI's thread), and the latest one's direction
        self._pressed_dir = 0
        self._taken = 0  # presses the loop has seen
        self.key_t: float | None = None  # loop time of the last press the loop took
        self.released_t: float | None = None  # loop time the target last went to zero after a key
        self.rest_t: float | None = None  # loop time the reference last came to rest after moving
        self.target = 0.0  # rad/s of q1: what the keys ask for now
        self._dir = 0
        self._q1, self._dq1, self._ddq1 = q1_from, 0.0, 0.0
        self._t: float | None = None

    @classmethod
    def from_config(cls, cfg: RigConfig, q1_from: float) -> JogMotion:
        """The jog for cfg's rule from q1 = q1_from: the speed from STOP_S, the range from the marks."""
        con = LineConstraint.from_config(cfg)
        a = cfg.approach
        start, end = float(pose_at(cfg, "start", con)[0]), float(pose_at(cfg, "end", con)[0])
        speed = min(a.max_velocity, a.max_acceleration * (STOP_S - DEADMAN_S))
        return cls(q1_from, min(start, end, q1_from), max(start, end, q1_from), speed=speed,
                   max_acceleration=a.max_acceleration, period=cfg.timing.period, direction=end - start)

    def key(self, direction: int) -> None:
        """A press or repeat: +1 toward the end mark, -1 toward the start (any thread)."""
        with self._lock:
            self._pressed += 1
            self._pressed_dir = 1 if direction > 0 else -1

    def advance(self, t: float) -> None:
        """The loop's cycle at time t (s): take the keys, set the target, step the reference."""
        with self._lock:
            pressed, direction = self._pressed, self._pressed_dir
        if pressed != self._taken:
            self._taken = pressed
            self.key_t, self._dir = t, direction
        held = self.key_t is not None and t - self.key_t < self.deadman_s
        target = self._dir * self._sign * self.speed if held else 0.0
        if target == 0.0 and self.target != 0.0:
            self.released_t = t
        self.target = target
        dt = self.period if self._t is None else t - self._t
        self._t = t
        if dt <= 0.0:
            return
        # Stop on a bound, not past it: no faster toward it than braking at max_acceleration allows.
        a = self.accel
        v = min(target, math.sqrt(2.0 * a * max(self.high - self._q1, 0.0)))
        v = max(v, -math.sqrt(2.0 * a * max(self._q1 - self.low, 0.0)))
        dv = min(max(v - self._dq1, -a * dt), a * dt)
        dq1 = self._dq1 + dv
        q1 = self._q1 + 0.5 * (self._dq1 + dq1) * dt
        if not self.low <= q1 <= self.high:
            q1, dq1 = min(max(q1, self.low), self.high), 0.0
        if dq1 == 0.0 and self._dq1 != 0.0:
            self.rest_t = t
        self._q1, self._ddq1, self._dq1 = q1, (dq1 - self._dq1) / dt, dq1

    def q1(self, t: float) -> tuple[float, float, float]:
        """(q1d, q̇1d, q̈1d): the reference the last advance set (t is the cycle's, the same)."""
        return self._q1, self._dq1, self._ddq1

    @property
    def still(self) -> bool:
        """No key held and the reference at rest."""
        return self.target == 0.0 and self._dq1 == 0.0
