"""Causal Savitzky–Golay: a least-squares polynomial through the last N samples, differentiated at the newest.

Exact (no bias, no lag) for motions of degree <= polyorder; the weights for the nominal grid are computed
once. When a late or missed cycle puts the window off the grid, the weights are recomputed from the real
sample times until the irregular sample has left the window, so a doubled dt gives the right fit, not a spike.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .base import EstimationError, Estimator


def fit_weights(tau: np.ndarray, polyorder: int) -> np.ndarray:
    """Rows c_i = W[i] @ q of the least-squares fit q(tau) = sum c_i tau^i; tau in periods, newest at 0."""
    vander = np.vander(tau, polyorder + 1, increasing=True)
    return np.linalg.pinv(vander)


class SavitzkyGolay(Estimator):
    def __init__(self, n: int, period: float, window: int, polyorder: int = 2, **kw: Any) -> None:
        if not 1 <= polyorder < window:
            raise EstimationError(
                f"savgol needs 1 <= polyorder < window, got polyorder={polyorder}, window={window}"
            )
        self.provides_acceleration = polyorder >= 2
        super().__init__(n, period, **kw)
        self.window = int(window)
        self.polyorder = int(polyorder)
        self._grid = np.arange(-(self.window - 1), 1, dtype=float)
        self._w = fit_weights(self._grid, self.polyorder)
        self._t = np.zeros(self.window)
        self._q = np.zeros((self.window, self.n))

    def _reset(self, q: np.ndarray, t: float, dq: np.ndarray) -> None:
        # A history consistent with 'at q moving at dq': the first fits see no step.
        self._t = t + self._grid * self.period
        self._q = q[None, :] + (self._t - t)[:, None] * dq[None, :]

    def _step(self, q: np.ndarray, t: float, dt: float) -> tuple[np.ndarray, np.ndarray | None]:
        self._t[:-1] = self._t[1:]
        self._t[-1] = t
        self._q[:-1] = self._q[1:]
        self._q[-1] = q
        tau = (self._t - t) / self.period
        w = self._w if np.allclose(tau, self._grid, rtol=0.0, atol=1e-6) else fit_weights(tau, self.polyorder)
        velocity = (w[1] @ self._q) / self.period
        acceleration = 2.0 * (w[2] @ self._q) / self.period**2 if self.polyorder >= 2 else None
        return velocity, acceleration
