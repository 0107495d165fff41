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
        self._nominal = self._matrices(self.period)
        self._x = np.zeros((self.order, self.n))

    def _matrices(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(F, K): the constant-velocity (or -acceleration) prediction over dt and the corrector gains."""
        g = np.array(tracking_gains(self.order, self.bandwidth_hz, dt))
        f = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])[: self.order, : self.order]
        return f, (g / dt ** np.arange(self.order))[:, None]

    def _reset(self, q: np.ndarray, t: float, dq: np.ndarray) -> None:
        self._x = np.zeros((self.order, self.n))
        self._x[0] = q
        self._x[1] = dq

    def _step(self, q: np.ndarray, t: float, dt: float) -> tuple[np.ndarray, np.ndarray | None]:
        f, k = self._nominal if abs(dt - self.period) <= 1e-9 * self.period else self._matrices(dt)
        x = f @ self._x  # predict
        x += k * (q - x[0])  # correct with the innovation
        self._x = x
        return x[1].copy(), (x[2].copy() if self.order == 3 else None)
