"""Causal Savitzky–Golay: a least-squares polynomial through the last N samples, differentiated at the newest.

Exact (no bias, no lag) for motions of degree <= polyorder; the weights for the nominal grid are computed
once. When a late or missed cycle puts the window off the grid, the weights are recomputed from the real
sample times until the irregular interval has left the window, so a doubled dt gives the right fit, not a
spike.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .base import EstimationError, Estimator


def fit_weights(tau: np.ndarray, polyorder: int) -> np.ndarray:
    """Rows c_i = W[i] @ q of the least-squares fit q(tau) = sum c_i tau^i (tau in periods, newest at 0).

    Solved in s = tau / span (in [-1, 0]) by the normal equations, which are well conditioned there.
    """
    span = max(float(-tau.min()), 1.0)
    v = np.vander(tau / span, polyorder + 1, increasing=True)
    w = np.linalg.solve(v.T @ v, v.T)
    return w / (span ** np.arange(polyorder + 1))[:, None]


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
        self._w_grid = fit_weights(self._grid, self.polyorder)
        self._v_row = self._w_grid[1] / self.period
        self._a_row = 2.0 * self._w_grid[2] / self.period**2 if self.polyorder >= 2 else None
        self._t = np.zeros(self.window)
        self._q = np.zeros((self.window, self.n))
        self._off_grid = 0  # steps for which an irregular interval is still inside the window

    def c_params(self) -> dict[str, object]:
        """The constants the compiled twin needs beside the public parameters: the rest test's time
        tolerance, the fit's grid and its rows for q̇ and q̈ on the grid (zeros when polyorder < 2)."""
        a_row = self._a_row if self._a_row is not None else np.zeros(self.window)
        return {"window_eps": self._window_eps, "grid": self._grid, "v_row": self._v_row, "a_row": a_row}

    def _reset(self, q: np.ndarray, t: float, dq: np.ndarray) -> None:
        # A history consistent with 'at q moving at dq': the first fits see no step.
        self._t = t + self._grid * self.period
        self._q = q[None, :] + (self._t - t)[:, None] * dq[None, :]
        self._off_grid = 0

    def _step(self, q: np.ndarray, t: float, dt: float) -> tuple[np.ndarray, np.ndarray | None]:
        self._t[:-1] = self._t[1:]
        self._t[-1] = t
        self._q[:-1] = self._q[1:]
        self._q[-1] = q
        if abs(dt - self.period) > 1e-6 * self.period:
            self._off_grid = self.window - 1  # the new interval spans the window's last N-1 fits
        if self._off_grid > 0:
            self._off_grid -= 1
            w = fit_weights((self._t - t) / self.period, self.polyorder)
            v_row = w[1] / self.period
            a_row = 2.0 * w[2] / self.period**2 if self.polyorder >= 2 else None
        else:
            v_row, a_row = self._v_row, self._a_row
        return v_row @ self._q, (a_row @ self._q if a_row is not None else None)
