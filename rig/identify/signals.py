"""q̇ and q̈ from the recorded q, offline (the whole record is there): zero-phase in both ways.

- `periodic`: a periodic excitation's whole periods averaged into one (noise variance / P), then
  differentiated in the frequency domain, keeping the harmonics up to a cutoff (Swevers et al. 1997): an
  ideal zero-phase low-pass, exact for a q whose harmonics all lie below the cutoff. τ is averaged the same
  way but not truncated (it is not band-limited: τ is nonlinear in q).
- `filtered`: any record: a Butterworth low-pass run forwards and backwards (scipy.signal.filtfilt, zero
  phase), then central differences; τ through the same filter, so that q and τ keep the same delay (none)
  and the same attenuation at the frequencies that matter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import butter, sosfiltfilt

from rig.errors import RigError


class SignalError(RigError):
    """The record cannot give derivatives (too short for the filter, periods that do not fit)."""


@dataclass(frozen=True)
class Derived:
    q: np.ndarray  # (N, n) rad
    dq: np.ndarray  # (N, n) rad/s
    ddq: np.ndarray  # (N, n) rad/s²
    tau: np.ndarray  # (N, n) N·m, commanded, treated as q was
    averaged: int  # periods averaged into each row (1: none)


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
    q_bar = q[: p * k].reshape(p, k, n).mean(axis=0)
    tau_bar = tau[: p * k].reshape(p, k, n).mean(axis=0)
    spectrum = np.fft.rfft(q_bar, axis=0)
    freq = np.fft.rfftfreq(k, dt)
    spectrum[freq > cutoff_hz] = 0.0
    if k % 2 == 0:
        spectrum[-1] = 0.0  # the Nyquist bin has no derivative that is real
    jw = (2j * np.pi * freq)[:, None]
    smooth = np.fft.irfft(spectrum, n=k, axis=0)
    dq = np.fft.irfft(jw * spectrum, n=k, axis=0)
    ddq = np.fft.irfft(jw * jw * spectrum, n=k, axis=0)
    return Derived(smooth, dq, ddq, tau_bar, p)


def filtered(q: np.ndarray, tau: np.ndarray, dt: float, cutoff_hz: float, order: int = 4) -> Derived:
    """Zero-phase Butterworth of q and τ, then central differences (first order at the ends)."""
    nyquist = 0.5 / dt
    if not 0 < cutoff_hz < nyquist:
        raise SignalError(f"cutoff {cutoff_hz:g} Hz must lie between 0 and the Nyquist frequency "
                          f"{nyquist:g} Hz")
    sos = butter(order, cutoff_hz / nyquist, output="sos")
    pad = 3 * (2 * len(sos) + 1)  # sosfiltfilt's default padding
    if q.shape[0] <= pad:
        raise SignalError(f"{q.shape[0]} samples are too few for the zero-phase filter (more than {pad})")
    qf = sosfiltfilt(sos, q, axis=0)
    tf = sosfiltfilt(sos, tau, axis=0)
    dq = np.gradient(qf, dt, axis=0)
    ddq = np.gradient(dq, dt, axis=0)
    return Derived(qf, dq, ddq, tf, 1)
