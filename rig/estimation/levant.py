"""Levant's first-order robust exact differentiator (super-twisting), integrated by Euler steps.

For |d²q/dt²| <= L it converges in finite time; with sampling step h the error is O(L h) and with
measurement noise e it is O(sqrt(L e)), so on a quantised encoder it chatters at about lambda0 L h.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .base import EstimationError, Estimator


class LevantDifferentiator(Estimator):
    def __init__(
        self, n: int, period: float, lipschitz: float, lambda0: float = 1.1, lambda1: float = 1.5, **kw: Any
    ) -> None:
        super().__init__(n, period, **kw)
        if not (lipschitz > 0 and lambda0 > 0 and lambda1 > 0):
            raise EstimationError(
                f"levant needs lipschitz, lambda0, lambda1 > 0, got {lipschitz}, {lambda0}, {lambda1}"
            )
        self.lipschitz = float(lipschitz)
        self._k0 = lambda0 * self.lipschitz
        self._k1 = lambda1 * math.sqrt(self.lipschitz)
        self._z0 = np.zeros(self.n)
        self._z1 = np.zeros(self.n)

    def _reset(self, q: np.ndarray, t: float, dq: np.ndarray) -> None:
        self._z0 = q.copy()
        self._z1 = dq.copy()

    def _step(self, q: np.ndarray, t: float, dt: float) -> tuple[np.ndarray, None]:
        # A late sample is integrated in steps no longer than the period, holding the new sample.
        steps = max(1, math.ceil(dt / self.period - 1e-9))
        h = dt / steps
        z0, z1 = self._z0, self._z1
        for _ in range(steps):
            e = z0 - q
            s = np.sign(e)
            z0 = z0 + h * (z1 - self._k1 * np.sqrt(np.abs(e)) * s)
            z1 = z1 - (h * self._k0) * s
        self._z0, self._z1 = z0, z1
        return z1.copy(), None
