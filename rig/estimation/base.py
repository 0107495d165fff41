"""What every velocity estimator shares: the interface, the input checks and the rest (stopped-joint) logic.

An estimator is fed one sample per cycle: the joint angles q (n,) in rad and the sample time t in s.
The checks live here once so that no method can let a bad sample turn into a silent NaN.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Protocol, runtime_checkable

import numpy as np

from rig.errors import RigError


class EstimationError(RigError):
    """A sample an estimator cannot use: wrong shape, not finite, time not moving forward, too long a gap."""


@runtime_checkable
class VelocityEstimator(Protocol):
    """The interface the HAL and the controllers rely on."""

    n: int
    velocity: np.ndarray
    acceleration: np.ndarray | None

    def reset(self, q: np.ndarray, t: float, dq: np.ndarray | None = None) -> None: ...

    def update(self, q: np.ndarray, t: float, tau: np.ndarray | None = None) -> np.ndarray: ...


class Estimator(ABC):
    """Common frame: check the sample, run the method's step, then zero the joints found at rest.

    `period` is the nominal sample interval; a real interval may be anything in (0, max_gap]. The first
    `update` without a `reset` initialises, as `reset(q, t)` would, and returns zeros.

    Rest logic (integer-count, see README): a joint whose angle has stayed within `rest_tolerance` rad of
    one value for at least `rest_window` s reads exactly 0 rad/s (and 0 rad/s²). Such a joint moved less
    than rest_tolerance in that time, so its mean speed is below rest_tolerance / rest_window, which is
    what any estimator could resolve; the method's own state keeps running, so leaving rest is smooth.
    """

    provides_acceleration = False
    core = "python"  # which implementation this object is (meta.yaml's cores: rig.kernel.ran)

    def __init__(
        self,
        n: int,
        period: float,
        *,
        rest_window: float = 0.0,
        rest_tolerance: np.ndarray | float = 0.0,
        max_gap: float | None = None,
    ) -> None:
        if n < 1:
            raise EstimationError(f"an estimator needs at least one joint, got n={n}")
        if not (np.isfinite(period) and period > 0):
            raise EstimationError(f"sample period must be a positive number of seconds, got {period!r}")
        self.n = int(n)
        self.period = float(period)
        self.max_gap = float(max_gap) if max_gap is not None else 20.0 * self.period
        self.rest_window = float(rest_window)
        self.rest_tolerance = np.broadcast_to(np.asarray(rest_tolerance, dtype=float), (self.n,)).copy()
        self.velocity = np.zeros(self.n)
        self.acceleration: np.ndarray | None = np.zeros(self.n) if self.provides_acceleration else None
        self.t: float | None = None
        self._tau: np.ndarray | None = None  # the torque of the current update, for model-based methods
        # Per joint, as floats (three of them: cheaper than numpy calls every cycle):
        self._anchor = [0.0] * self.n  # the angle each joint has stayed near ...
        self._rest_from = [math.inf] * self.n  # ... and the time from which it counts as at rest

    # -- the interface -------------------------------------------------------------------------------
    def reset(self, q: np.ndarray, t: float, dq: np.ndarray | None = None) -> None:
        """Start from angle q at time t, moving at dq (default: at rest, as at activation)."""
        t = self._check_t(t)
        q = self._check_q(q, t)
        dq = np.zeros(self.n) if dq is None else self._check_vector(dq, "dq", t)
        self.t = t
        self._anchor = q.tolist()
        # A reset at rest counts as rest already: activation reads exactly zero from the first sample.
        moving_from = t + self._window_eps
        self._rest_from = [moving_from if v != 0.0 else t for v in dq.tolist()]
        self._reset(q, t, dq)
        acceleration = np.zeros(self.n) if self.acceleration is not None else None
        self.velocity, self.acceleration = self._apply_rest(q, t, dq.copy(), acceleration)

    def update(self, q: np.ndarray, t: float, tau: np.ndarray | None = None) -> np.ndarray:
        """Take the sample (q, t); return the velocity estimate (n,) in rad/s (it is also .velocity).

        tau (n,) N·m is the torque commanded over the interval that ends at this sample (the previous
        cycle's command, held by the drives). A model-based estimator uses it; the others ignore it, and
        with None a model-based one falls back to its model-free form for this step.
        """
        t = self._check_t(t)
        q = self._check_q(q, t)
        self._tau = None if tau is None else self._check_vector(tau, "tau", t)
        if self.t is None:
            self.reset(q, t)
            return self.velocity.copy()
        dt = t - self.t
        if not dt > 0:
            raise EstimationError(
                f"sample time t={t!r} s is not after the previous sample's t={self.t!r} s (dt={dt!r} s)"
            )
        if dt > self.max_gap:
            raise EstimationError(
                f"gap of {dt:.6g} s before sample t={t!r} s exceeds max_gap {self.max_gap:.6g} s; "
                "reset the estimator after a stall"
            )
        velocity, acceleration = self._step(q, t, dt)
        self.t = t
        if acceleration is None:
            acceleration = self.acceleration
        self.velocity, self.acceleration = self._apply_rest(q, t, velocity, acceleration)
        return self.velocity  # a fresh array each cycle: the methods keep their state elsewhere

    def update_values(self, q: np.ndarray, t: float, tau: np.ndarray | None = None) -> tuple[float, ...]:
        """update() as a tuple of floats (the loop's form; the compiled estimators make no array for it)."""
        return tuple(self.update(q, t, tau).tolist())

    # -- what a method provides ------------------------------------------------------------------------
    @abstractmethod
    def _reset(self, q: np.ndarray, t: float, dq: np.ndarray) -> None:
        """Set the method's state to 'at q, moving at dq, at time t' so the next output has no transient."""

    @abstractmethod
    def _step(self, q: np.ndarray, t: float, dt: float) -> tuple[np.ndarray, np.ndarray | None]:
        """Advance by dt > 0 to sample (q, t); return (velocity, acceleration or None)."""

    # -- shared machinery ------------------------------------------------------------------------------
    @property
    def _window_eps(self) -> float:
        """rest_window, a hair short so that a window of whole periods is not missed by rounding."""
        return self.rest_window * (1.0 - 1e-9)

    def _apply_rest(
        self, q: np.ndarray, t: float, velocity: np.ndarray, acceleration: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Zero the joints at rest in the fresh arrays velocity, acceleration (written in place)."""
        if self.rest_window <= 0:
            return velocity, acceleration
        anchor, rest_from, tol = self._anchor, self._rest_from, self.rest_tolerance.tolist()
        start = t + self._window_eps
        all_moved = True
        for i, x in enumerate(q.tolist()):
            if abs(x - anchor[i]) > tol[i]:  # moved: a new anchor, at rest only rest_window from now
                anchor[i] = x
                rest_from[i] = start
            else:
                all_moved = False
        if all_moved:  # the common case while moving: nothing can be at rest
            return velocity, acceleration
        for i, since in enumerate(rest_from):
            if since <= t:  # still since rest_window: at rest
                velocity[i] = 0.0
                if acceleration is not None:
                    acceleration[i] = 0.0
        return velocity, acceleration

    def _check_t(self, t: float) -> float:
        try:
            value = float(t)
        except (TypeError, ValueError):
            raise EstimationError(f"sample time must be a number of seconds, got {t!r}") from None
        if not math.isfinite(value):
            raise EstimationError(f"sample time is not finite: t={value!r}")
        return value

    def _check_vector(self, x: np.ndarray, name: str, t: float) -> np.ndarray:
        a = np.asarray(x, dtype=float)
        if a.shape != (self.n,):
            raise EstimationError(f"{name} at t={t!r} s has shape {a.shape}, expected ({self.n},)")
        # A finite sum means finite entries; an infinite one may be an overflow only: then look at each.
        # (Python floats: no overflow warning, and cheaper than np.isfinite(a).all() on three values.)
        values = a.tolist()
        if not math.isfinite(sum(values)) and not all(math.isfinite(v) for v in values):
            j = int(np.flatnonzero(~np.isfinite(a))[0])
            raise EstimationError(f"{name}[{j}] (joint {j + 1}) at t={t!r} s is not finite: {float(a[j])!r}")
        return a

    def _check_q(self, q: np.ndarray, t: float) -> np.ndarray:
        return self._check_vector(q, "q", t)
