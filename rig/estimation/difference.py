"""Backward difference: the baseline every other estimator is measured against."""

from __future__ import annotations

import numpy as np

from .base import Estimator


class BackwardDifference(Estimator):
    """v_k = (q_k - q_{k-1}) / dt_k: no lag beyond dt/2, all of the quantisation noise (sqrt(2)·count/dt)."""

    def _reset(self, q: np.ndarray, t: float, dq: np.ndarray) -> None:
        self._q = q.copy()

    def _step(self, q: np.ndarray, t: float, dt: float) -> tuple[np.ndarray, None]:
        v = (q - self._q) / dt
        self._q = q.copy()
        return v, None
