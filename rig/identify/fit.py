"""Weighted least squares of τ = Y π: each joint's rows weighted by its residual noise, the covariance.

Ordinary least squares first; each joint's residual standard deviation σ_i then weights its rows (1/σ_i),
the weighted problem is solved again and σ_i re-estimated from its residuals. With the rows so weighted
the residual has unit variance when the model holds, so cov(π̂) = s² (ÃᵀÃ)⁻¹ with s² = ‖r̃‖² / (ν − p)
(≈ 1) and the standard deviations are its diagonal's roots. The rows went through a low-pass
(rig.identify.signals), so only a fraction f of them are independent: ν = f · rows, and a joint's white
noise σ_i is its residual's RMS over √f (the residual holds only the band's share of the noise).

With `ratios`, joints 2..n's torque constants relative to joint 1's are fitted too: the applied torque is
g_i τ_i, and Y_i π = g_i τ_i is linear in (π, g_2/g_1, ...) once g_1 is the unit: π is then in joint 1's
torque units (the common scale of the torque constants and the inertias stays unknown: docs/identify.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .regressor import BaseSet
from .signals import Derived

FLOOR = 1e-12  # of a joint's RMS torque: the residual of a noise-free record is rounding, not zero


@dataclass(frozen=True)
class Fit:
    names: tuple[str, ...]  # the base set's, then the ratios' (G2, G3) if fitted
    estimate: np.ndarray  # (p,)
    cov: np.ndarray  # (p, p)
    sigma: np.ndarray  # (n,) N·m, each joint's residual standard deviation (the weights)
    condition: float  # of the regressor Y as stacked (unweighted), the design's figure of merit
    rows: int
    dof: int

    @property
    def std(self) -> np.ndarray:
        return np.sqrt(np.diag(self.cov))


def stack(base: BaseSet, data: list[Derived],
          ratios: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A (rows, p), b (rows,), the joint of each row, its independent fraction) over every record; rows
    ordered sample by joint."""
    n = base.n
    blocks, targets, joints, fractions = [], [], [], []
    for d in data:
        y = d.regressor(base)  # (N, n, p), filtered as τ was
        if ratios:
            extra = np.zeros((*y.shape[:2], n - 1))
            for i in range(1, n):
                extra[:, i, i - 1] = -d.target[:, i]
            y = np.concatenate([y, extra], axis=2)
            target = d.target.copy()
            target[:, 1:] = 0.0
        else:
            target = d.target
        blocks.append(y.reshape(-1, y.shape[2]))
        targets.append(target.reshape(-1))
        joints.append(np.tile(np.arange(n), y.shape[0]))
        fractions.append(np.full(y.shape[0] * n, d.fraction))
    return np.vstack(blocks), np.concatenate(targets), np.concatenate(joints), np.concatenate(fractions)


def weighted_least_squares(base: BaseSet, data: list[Derived], *, ratios: bool = False) -> Fit:
    a, b, joint, fraction = stack(base, data, ratios)
    n = base.n
    names = base.names + tuple(f"G{i}" for i in range(2, n + 1)) if ratios else base.names
    p = a.shape[1]
    rows = float(fraction.sum())  # the independent ones
    if rows <= 2 * p:
        raise ValueError(f"{rows:.0f} independent equations for {p} parameters: record longer or widen "
                         "the band")
    tau_rms = np.array([np.sqrt(np.mean(np.concatenate([d.target[:, i] for d in data]) ** 2))
                        for i in range(n)])
    floor = FLOOR * np.maximum(tau_rms, 1e-300)
    x = np.linalg.lstsq(a, b, rcond=None)[0]
    sigma = _sigma(a @ x - b, joint, fraction, n, floor, rows, p)
    for _ in range(2):  # weights from the last residual; twice settles them (the second changes < 1 %)
        w = 1.0 / sigma[joint]
        aw, bw = a * w[:, None], b * w
        x = np.linalg.lstsq(aw, bw, rcond=None)[0]
        sigma = _sigma(a @ x - b, joint, fraction, n, floor, rows, p)
    w = 1.0 / sigma[joint]
    aw, rw = a * w[:, None], (a @ x - b) * w
    s2 = float(rw @ rw) / (rows - p)
    cov = s2 * np.linalg.inv(aw.T @ aw)
    return Fit(names, x, cov, sigma, float(np.linalg.cond(a[:, : base.size])), int(round(rows)),
               int(round(rows - p)))


def _sigma(residual: np.ndarray, joint: np.ndarray, fraction: np.ndarray, n: int, floor: np.ndarray,
           rows: float, p: int) -> np.ndarray:
    """Each joint's white noise standard deviation from its residual, corrected for the band (÷ f) and
    for the parameters fitted (ν − p dof)."""
    scale = rows / (rows - p)
    out = np.array([np.sqrt(np.mean(residual[joint == i] ** 2 / fraction[joint == i]) * scale)
                    for i in range(n)])
    return np.maximum(out, floor)
