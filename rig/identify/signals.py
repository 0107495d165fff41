"""q̇ and q̈ from the recorded q, offline (the whole record is there): zero-phase in both ways.

- `periodic`: a periodic excitation's whole periods averaged into one (noise variance / P), then
  differentiated in the frequency domain, keeping the harmonics up to a cutoff (Swevers et al. 1997): an
  ideal zero-phase low-pass, exact for a q whose harmonics all lie below the cutoff.
- `filtered`: any record: a Butterworth low-pass run forwards and backwards (scipy.signal.filtfilt, zero
  phase), then central differences.

Either way τ and the regressor's columns go through the same low-pass (`Derived.band`, parallel
filtering): what the PD puts into τ in response to the encoders' quantization lies mostly above the cutoff,
and filtered on both sides the equation τ = Y π still holds. The filtered rows are not independent: only
`fraction` of them carry independent noise (the kept band over the Nyquist band), which the fit's degrees of
freedom and covariance account for (rig.identify.fit).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.signal import butter, sosfiltfilt

from rig.errors import RigError

from .regressor import BaseSet


class SignalError(RigError):
    """The record cannot give derivatives (too short for the filter, periods that do not fit)."""


@dataclass(frozen=True)
class Derived:
    q: np.ndarray  # (N, n) rad
    dq: np.ndarray  # (N, n) rad/s
    ddq: np.ndarray  # (N, n) rad/s²
    tau: np.ndarray  # (N, n) N·m, commanded, through `band`
    averaged: int  # periods averaged into each row (1: none)
    band: Callable[[np.ndarray], np.ndarray]  # applied to the regressor (axis 0) to match what τ went through
    fraction: float  # of the rows that are independent (the kept band / the Nyquist band)
    trim: int = 0  # rows left out at each end after filtering (the zero-phase filter's transients)

    def regressor(self, base: BaseSet) -> np.ndarray:
        """Y (N', n, p) of these states through `band`, the trimmed rows left out."""
        y = self.band(base.regressor(self.q, self.dq, self.ddq))
        return y[self.trim: y.shape[0] - self.trim]

    @property
    def target(self) -> np.ndarray:
        """τ (N', n) of the rows `regressor` keeps."""
        return self.tau[self.trim: self.tau.shape[0] - self.trim]


def periodic(q: np.ndarray, tau: np.ndarray, dt: float, period: float, cutoff_hz: float) -> Derived:
    """q and τ of P whole periods laid end to end (P·K rows, K = period / dt) -> one averaged period."""
    k = int(round(period / dt))
    if k < 4 or abs(k * dt - period) > 1e-6 * period:
        raise SignalError(f"the excitation's period {period:g} s is not a whole number of samples "
                          f"of {dt:g} s")
    p = q.shape[0] // k
    if p < 1:
        raise SignalError(f"{q.shape[0]} samples hold no whole period of {k}")
    n = q.shape[1]
    freq = np.fft.rfftfreq(k, dt)
    keep = freq <= cutoff_hz
    if k % 2 == 0:
        keep[-1] = False  # the Nyquist bin has no derivative that is real
    if keep.sum() < 2:
        raise SignalError(f"cutoff {cutoff_hz:g} Hz keeps no harmonic of the {period:g} s period")

    def band(x: np.ndarray) -> np.ndarray:
        spectrum = np.fft.rfft(x, axis=0)
        spectrum[~keep] = 0.0
        return np.fft.irfft(spectrum, n=k, axis=0)

    q_bar = q[: p * k].reshape(p, k, n).mean(axis=0)
    tau_bar = tau[: p * k].reshape(p, k, n).mean(axis=0)
    spectrum = np.fft.rfft(q_bar, axis=0)
    spectrum[~keep] = 0.0
    jw = (2j * np.pi * freq)[:, None]
    smooth = np.fft.irfft(spectrum, n=k, axis=0)
    dq = np.fft.irfft(jw * spectrum, n=k, axis=0)
    ddq = np.fft.irfft(jw * jw * spectrum, n=k, axis=0)
    independent = 2 * int(keep.sum()) - 1  # the mean, and a cosine and a sine per harmonic
    return Derived(smooth, dq, ddq, band(tau_bar), p, band, min(1.0, independent / k))


def filtered(q: np.ndarray, tau: np.ndarray, dt: float, cutoff_hz: float, order: int = 4) -> Derived:
    """Zero-phase Butterworth of q and τ, then central differences (first order at the ends)."""
    nyquist = 0.5 / dt
    if not 0 < cutoff_hz < nyquist:
        raise SignalError(f"cutoff {cutoff_hz:g} Hz must lie between 0 and the Nyquist frequency "
                          f"{nyquist:g} Hz")
    sos = butter(order, cutoff_hz / nyquist, output="sos")
    trim = int(math.ceil(3.0 / (cutoff_hz * dt)))  # three of the cutoff's periods: its transients decay
    if q.shape[0] <= 4 * trim:
        raise SignalError(f"{q.shape[0]} samples are too few for the zero-phase filter at {cutoff_hz:g} Hz "
                          f"(more than {4 * trim}: {trim} are its transient at either end)")

    def band(x: np.ndarray) -> np.ndarray:
        return sosfiltfilt(sos, x, axis=0)

    qf = band(q)
    dq = np.gradient(qf, dt, axis=0)
    ddq = np.gradient(dq, dt, axis=0)
    # The regressor goes through the filter too (its Coulomb column's steps above all, as τ's): its linear
    # part twice, with q and after, which costs nothing where the motion is, far below the cutoff. The
    # filter passes white noise's power as an ideal band of ≈ 0.9 fc: the independent fraction, roughly.
    return Derived(qf, dq, ddq, band(tau), 1, band, min(1.0, 0.9 * cutoff_hz / nyquist), trim)
