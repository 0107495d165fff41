"""A steady reading: every channel's std, and the change between the window's halves, under a threshold.

The std catches noise and vibration (a swinging mass); the halves catch a slow drift or creep that a
short window's std would miss.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Steadiness:
    ok: bool
    std: np.ndarray  # (6,) N
    drift: np.ndarray  # (6,) N, |mean of second half - mean of first half|
    threshold: float

    def worst(self) -> str:
        """The channel that moves most, in words (for a refusal or a prompt)."""
        j_std, j_drift = int(np.argmax(self.std)), int(np.argmax(self.drift))
        if self.std[j_std] >= self.drift[j_drift]:
            return f"channel F{j_std + 1} std {self.std[j_std]:.4g} N > {self.threshold:g} N"
        return f"channel F{j_drift + 1} drifts {self.drift[j_drift]:.4g} N > {self.threshold:g} N"


def steadiness(forces: np.ndarray, threshold: float) -> Steadiness:
    f = np.asarray(forces, dtype=float)
    half = len(f) // 2
    std = f.std(axis=0, ddof=1)
    drift = np.abs(f[half:].mean(axis=0) - f[:half].mean(axis=0))
    return Steadiness(bool((std <= threshold).all() and (drift <= threshold).all()), std, drift, threshold)
