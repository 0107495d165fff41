"""Tracking observer (PLL): a predictor-corrector on position, velocity (and acceleration).

Gains place every closed-loop pole at p = exp(-2 pi bandwidth dt), i.e. critically damped as ODrive's and
moteus's encoder PLLs (kp = 2 w, ki = w²): for order 2 the gains 1 - p², (1 - p)² are those of the
exact discretisation, ODrive's Euler form kp·dt, ki·dt² being their first-order expansion. The gains are
recomputed for each real dt, so a late or missed cycle is predicted across with the same bandwidth.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .base import EstimationError, Estimator


def tracking_gains(order: int, bandwidth_hz: float, dt: float) -> tuple[float, ...]:
    """Dimensionless corrector gains (g_q, g_v, g_a) putting all poles of the loop at exp(-w dt).

    With the innovation r = q - q_predicted: q += g_q r, v += g_v r / dt, a += g_a r / dt².
    """
    p = math.exp(-2.0 * math.pi * bandwidth_hz * dt)
    if order == 2:
        return (1.0 - p * p, (1.0 - p) ** 2)
    if order == 3:
        # alpha-beta-gamma: characteristic polynomial (z - p)^3.
        return (1.0 - p**3, 1.5 * (1.0 - p) ** 2 * (1.0 + p), (1.0 - p) ** 3)
    raise EstimationError(f"tracking observer order must be 2 or 3, got {order}")


class TrackingObserver(Estimator):
    """Order 2: type-2 loop, lags a ramp in velocity by about 2/w. Order 3: type-3, exact for parabolas."""

    def __init__(self, n: int, period: float, bandwidth_hz: float, order: int = 3, **kw: Any) -> None:
        if order not in (2, 3):
            raise EstimationError(f"tracking observer order must be 2 or 3, got {order}")
        self.provides_acceleration = order == 3
        super().__init__(n, period, **kw)
        if not bandwidth_hz > 0:
            raise EstimationError(f"tracking bandwidth must be > 0 Hz, got {bandwidth_hz}")
        self.order = int(order)
        self.bandwidth_hz = float(bandwidth_hz)
        self._nominal = tracking_gains(self.order, self.bandwidth_hz, self.period)
        self._x = np.zeros((self.order, self.n))

    def _gains(self, dt: float) -> tuple[float, ...]:
        if abs(dt - self.period) <= 1e-9 * self.period:
            return self._nominal
        return tracking_gains(self.order, self.bandwidth_hz, dt)

    def _reset(self, q: np.ndarray, t: float, dq: np.ndarray) -> None:
        self._x = np.zeros((self.order, self.n))
        self._x[0] = q
        self._x[1] = dq

    def _step(self, q: np.ndarray, t: float, dt: float) -> tuple[np.ndarray, np.ndarray | None]:
        x = self._x
        g = self._gains(dt)
        if self.order == 3:
            x[0] += dt * x[1] + 0.5 * dt * dt * x[2]
            x[1] += dt * x[2]
        else:
            x[0] += dt * x[1]
        r = q - x[0]
        x[0] += g[0] * r
        x[1] += g[1] / dt * r
        if self.order == 3:
            x[2] += g[2] / (dt * dt) * r
            return x[1].copy(), x[2].copy()
        return x[1].copy(), None
