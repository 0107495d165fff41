"""The least-squares calibration: fit the channels on the known loads, then invert to a 6x6 matrix and bias.

The known loads are exact and the channels are noisy, so the regression that is unbiased runs that way:
F = A W + f0 (ordinary least squares, one channel at a time, design [W/FS, 1] as in checks). The
calibration the DAQ applies is its inverse, wrench = C F + b with C = inv(A), b = -C f0. Regressing W on
F instead would shrink C by the noise (errors in the regressors).

Standard uncertainties: channel j's parameters have covariance s_j^2 (X^T X)^-1 (s_j its residual std);
to first order [dC db] = -C [dA df0] Q with Q = [[C, b], [0, 1]], channels independent, hence
var(C_ik or b_i) = sum_j C_ij^2 s_j^2 (Q^T G Q)_kk with G = (X^T X)^-1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .checks import design_matrix
from .errors import FitError

MAX_MATRIX_CONDITION = 10.0  # scaled; the nominal map's is 1.22 (see scaled_condition)


@dataclass(frozen=True)
class Fit:
    matrix: np.ndarray  # C (6, 6): wrench per N of each differential force
    bias: np.ndarray  # b (6,): N, N·m
    forward: np.ndarray  # A (6, 6): N of each channel per unit of each wrench axis
    offset: np.ndarray  # f0 (6,): N, the channels at zero load
    channel_std: np.ndarray  # s_j (6,): N, residual std of each channel about the fit
    matrix_std: np.ndarray  # (6, 6) standard uncertainty of C
    bias_std: np.ndarray  # (6,) standard uncertainty of b
    design_condition: float  # of the sample-level design [W/FS, 1]
    matrix_condition: float  # of C scaled to full scales (scaled_condition)
    samples: int


def scaled_condition(matrix: np.ndarray, fs: np.ndarray, cell_range: float) -> float:
    """cond(diag(1/FS) C cell_range): dimensionless, so a broken channel shows, not the mix of N and N·m."""
    return float(np.linalg.cond(np.diag(1.0 / fs) @ matrix * cell_range))


def propagate_std(matrix: np.ndarray, bias: np.ndarray, gram_inv: np.ndarray,
                  channel_var: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Standard uncertainties of C and b from the channels' variances (the module docstring's formula)."""
    q = np.zeros((7, 7))
    q[:6, :6], q[:6, 6], q[6, 6] = matrix, bias, 1.0
    per_column = np.einsum("ik,ij,jk->k", q, gram_inv, q)  # (Q^T G Q)_kk
    var = (matrix**2 @ channel_var)[:, None] * per_column[None, :]
    std = np.sqrt(var)
    return std[:, :6], std[:, 6]


def gram_inverse(wrenches: np.ndarray, fs: np.ndarray) -> np.ndarray:
    """(X^T X)^-1 for the unscaled design [W, 1], computed through the scaled one for accuracy."""
    x = design_matrix(wrenches, fs)
    d = np.concatenate((1.0 / fs, [1.0]))
    return d[:, None] * np.linalg.inv(x.T @ x) * d[None, :]


def fit_calibration(wrenches: np.ndarray, forces: np.ndarray, fs: np.ndarray, cell_range: float,
                    max_condition: float = MAX_MATRIX_CONDITION) -> Fit:
    """C, b from per-sample known wrenches (n, 6) and measured forces (n, 6); refuses a fit unfit to use."""
    w = np.asarray(wrenches, dtype=float)
    f = np.asarray(forces, dtype=float)
    n = len(w)
    if n < 8:
        raise FitError(f"only {n} samples survive: a 6x6 matrix and a bias need more than 7")
    x = design_matrix(w, fs)
    design_cond = float(np.linalg.cond(x))
    if not np.isfinite(design_cond) or design_cond > 1e8:
        raise FitError(f"the design is singular (condition number {design_cond:.3g}): the loads that "
                       "survived do not determine the matrix")
    params, *_ = np.linalg.lstsq(x, f, rcond=None)  # (7, 6): rows for W/FS and for 1
    forward = (params[:6] / fs[:, None]).T  # A (6, 6)
    offset = params[6].copy()
    residual = f - x @ params
    channel_std = np.sqrt((residual**2).sum(axis=0) / (n - 7))
    forward_cond = float(np.linalg.cond(forward * fs[None, :] / cell_range))
    if not np.isfinite(forward_cond) or forward_cond > max_condition:
        raise FitError(
            f"the fitted sensor is ill-conditioned: scaled condition number {forward_cond:.3g} > "
            f"{max_condition:g} (the nominal map's is 1.22): a channel barely responds to some load; "
            f"sensitivity per channel {np.round(np.abs(forward * fs / cell_range).sum(axis=1), 3).tolist()}"
        )
    matrix = np.linalg.inv(forward)
    bias = -matrix @ offset
    matrix_std, bias_std = propagate_std(matrix, bias, gram_inverse(w, fs), channel_std**2)
    return Fit(matrix, bias, forward, offset, channel_std, matrix_std, bias_std, design_cond,
               scaled_condition(matrix, fs, cell_range), n)


def apply(matrix: np.ndarray, bias: np.ndarray, forces: np.ndarray) -> np.ndarray:
    """wrench = C F + b for each row of forces (n, 6)."""
    return np.asarray(forces, dtype=float) @ matrix.T + bias


@dataclass(frozen=True)
class NominalComparison:
    deviation_pct: np.ndarray  # (6, 6): (C - N)_ij * cell_range / FS_i, in % of axis i's full scale
    crosstalk_pct: np.ndarray  # (6, 6): what the nominal map reads on axis i per full-scale load on j, % FS_i
    gain_error_pct: np.ndarray  # (6,): nominal reading of a load on axis i, relative error in %


def compare_nominal(fit: Fit, nominal: np.ndarray, fs: np.ndarray, cell_range: float) -> NominalComparison:
    """How far the sensor departs from eqs. (15)-(26): per element, and as the nominal map's cross-talk."""
    deviation = (fit.matrix - nominal) * cell_range / fs[:, None] * 100.0
    k = nominal @ fit.forward  # nominal reading of a unit load on each axis
    crosstalk = k * fs[None, :] / fs[:, None] * 100.0
    gain = (np.diag(k) - 1.0) * 100.0
    np.fill_diagonal(crosstalk, 0.0)
    return NominalComparison(deviation, crosstalk, gain)
