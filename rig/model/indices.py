"""The performance indices of Section 7.2 from a run's samples.

- L2[x̃] = ( 1/(t_r − t_0) ∫ ‖x̃‖² dt )^½, an RMS over time. We read x̃ as the joint-space position error
  q − qd, so it is in rad ("L2_rad"): Table 4's unit "m" cannot belong to a joint error. Given the
  constraint, the same RMS of the end-effector's (x, y) error is offered in m ("L2_cartesian_m").
- E[τ] = Σ_i ∫ |τ_i| dt, N·m·s ("E_tau_Nms").
- E[λ] = Σ_i ∫ |λ_i| dt over whatever λ the caller passes ("E_lambda"): with λ = [Fx, Mz] of Section
  7.1 it adds N·s and N·m·s, as Table 4 does; "E_lambda_1", "E_lambda_2", ... are the terms.
Integrals are trapezoidal over the samples' own times (no assumption of a uniform step).
"""

from __future__ import annotations

import numpy as np

from .constraint import LineConstraint


def _trapezoid(y: np.ndarray, t: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def _as_2d(name: str, a: np.ndarray, n_samples: int) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[0] != n_samples:
        raise ValueError(f"{name} must have one row per sample ({n_samples}), got shape {np.shape(a)}")
    if not np.all(np.isfinite(arr)):
        row = int(np.argmin(np.isfinite(arr).all(axis=1)))
        raise ValueError(f"{name} has non-finite entries (first at sample {row})")
    return arr


def performance_indices(
    t: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    tau: np.ndarray,
    lam: np.ndarray,
    constraint: LineConstraint | None = None,
) -> dict[str, float]:
    """L2[x̃], E[τ], E[λ] of Section 7.2 over the samples (t (N,), q, qd, tau (N, n), lam (N, m))."""
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"t must be 1-D with at least 2 samples, got shape {t.shape}")
    if np.any(np.diff(t) <= 0):
        k = int(np.argmax(np.diff(t) <= 0)) + 1
        raise ValueError(f"t must increase strictly (not at sample {k}: {t[k - 1]} then {t[k]} s)")
    n = t.size
    q, qd, tau, lam = (_as_2d(k, v, n) for k, v in (("q", q), ("qd", qd), ("tau", tau), ("lam", lam)))
    if q.shape != qd.shape:
        raise ValueError(f"q and qd must have the same shape, got {q.shape} and {qd.shape}")
    span = float(t[-1] - t[0])
    err_sq = np.sum((q - qd) ** 2, axis=1)
    out = {
        "L2_rad": float(np.sqrt(_trapezoid(err_sq, t) / span)),
        "E_tau_Nms": float(sum(_trapezoid(np.abs(tau[:, i]), t) for i in range(tau.shape[1]))),
    }
    parts = [_trapezoid(np.abs(lam[:, i]), t) for i in range(lam.shape[1])]
    out["E_lambda"] = float(sum(parts))
    for i, p in enumerate(parts, start=1):
        out[f"E_lambda_{i}"] = float(p)
    if constraint is not None:
        xy, xy_d = constraint.tips_xy(q), constraint.tips_xy(qd)
        out["L2_cartesian_m"] = float(np.sqrt(_trapezoid(np.sum((xy - xy_d) ** 2, axis=1), t) / span))
    return out
