"""Backward difference, then a causal Butterworth low-pass (scipy.signal design, second-order sections).

scipy.signal is imported when a filter is designed, not with the package: it takes ~2 s to load here, and
every `rig run` imports rig.estimation whatever its estimator.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .base import EstimationError, Estimator


class ButterworthDifference(Estimator):
    """Low-passed backward difference.

    The filter runs at the nominal rate. After a late or missed cycle (dt ≈ m periods) the backward
    difference over dt, which is the mean velocity over the gap, is fed m times, so the filter's clock stays
    right and there is no spike. Reset sets each section to its steady state for the initial velocity
    (scipy's sosfilt_zi), so activation gives no transient.
    """

    def __init__(self, n: int, period: float, cutoff_hz: float, order: int = 2, **kw: Any) -> None:
        super().__init__(n, period, **kw)
        nyquist = 0.5 / period
        if not 0 < cutoff_hz < nyquist:
            raise EstimationError(
                f"butterworth cut-off {cutoff_hz} Hz must lie in (0, {nyquist:g}) Hz (below Nyquist)"
            )
        self.cutoff_hz = float(cutoff_hz)
        self.order = int(order)
        from scipy import signal

        self._sos = signal.butter(self.order, self.cutoff_hz, btype="low", fs=1.0 / period, output="sos")
        self._zi_unit = signal.sosfilt_zi(self._sos)  # (sections, 2): state for a unit constant input
        self._coef = [
            (float(b0), float(b1), float(b2), float(a1), float(a2)) for b0, b1, b2, _, a1, a2 in self._sos
        ]
        self._z = np.zeros((len(self._sos), 2, self.n))

    def _reset(self, q: np.ndarray, t: float, dq: np.ndarray) -> None:
        self._q = q.copy()
        self._z = self._zi_unit[:, :, None] * dq[None, None, :]

    def _filter(self, x: np.ndarray) -> np.ndarray:
        """One sample through the sections, transposed direct form II (scipy's sosfilt convention)."""
        for z, (b0, b1, b2, a1, a2) in zip(self._z, self._coef, strict=True):
            y = b0 * x + z[0]
            z[0] = b1 * x - a1 * y + z[1]
            z[1] = b2 * x - a2 * y
            x = y
        return x

    def _step(self, q: np.ndarray, t: float, dt: float) -> tuple[np.ndarray, None]:
        raw = (q - self._q) / dt
        self._q = q.copy()
        repeats = max(1, int(round(dt / self.period)))
        for _ in range(repeats):
            v = self._filter(raw)
        return v, None
