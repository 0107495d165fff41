"""How good a calibration is, per axis: residual RMS and max, 95 % uncertainty, in units and in % of FS.

Residuals are per sample, e = C F + b - W. On the fit set the 95 % uncertainty of one reading is
t(0.975, n - 7) * sqrt(sum e^2 / (n - 7)) (seven parameters per axis came from those samples); on a
held-out set nothing was fitted, so it is t(0.975, n) * RMS. Both cover noise and model misfit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

from rig.sensor.equations import WRENCH_AXES

from .checks import unexcited_directions
from .fit import apply, fit_calibration


@dataclass(frozen=True)
class AxisFigures:
    rms: np.ndarray  # (6,) N, N·m
    max: np.ndarray  # (6,) largest |residual|
    u95: np.ndarray  # (6,) 95 % uncertainty of one reading
    fs: np.ndarray  # (6,) the full scales the percentages refer to
    samples: int

    def pct(self, values: np.ndarray) -> np.ndarray:
        return values / self.fs * 100.0

    def as_dict(self) -> dict:
        def axes(v: np.ndarray) -> dict[str, float]:
            return {a: float(x) for a, x in zip(WRENCH_AXES, v, strict=True)}

        return {"samples": self.samples, "rms": axes(self.rms), "max": axes(self.max), "u95": axes(self.u95),
                "rms_pct_fs": axes(self.pct(self.rms)), "max_pct_fs": axes(self.pct(self.max)),
                "u95_pct_fs": axes(self.pct(self.u95))}


def residual_figures(residuals: np.ndarray, fs: np.ndarray, fitted_parameters: int) -> AxisFigures:
    """Figures of per-sample residuals (n, 6); fitted_parameters is 7 on the fit set, 0 on held-out data."""
    e = np.atleast_2d(np.asarray(residuals, dtype=float))
    n = len(e)
    dof = n - fitted_parameters
    if dof < 1:
        raise ValueError(f"{n} residuals leave no degree of freedom after {fitted_parameters} parameters")
    rms = np.sqrt(np.mean(e**2, axis=0))
    s = np.sqrt(np.sum(e**2, axis=0) / dof)
    return AxisFigures(rms, np.max(np.abs(e), axis=0), float(stats.t.ppf(0.975, dof)) * s, fs, n)


@dataclass(frozen=True)
class Validation:
    method: str  # "held-out steps" or "k-fold over steps (k = ...)"
    figures: AxisFigures | None
    residuals: np.ndarray | None  # (n, 6), aligned with `steps`
    steps: np.ndarray | None  # (n,) step number of each residual
    note: str = ""


def held_out(matrix: np.ndarray, bias: np.ndarray, wrenches: np.ndarray, forces: np.ndarray,
             steps: np.ndarray, fs: np.ndarray) -> Validation:
    e = apply(matrix, bias, forces) - wrenches
    return Validation("held-out steps", residual_figures(e, fs, 0), e, np.asarray(steps))


def k_fold(wrenches: np.ndarray, forces: np.ndarray, steps: np.ndarray, fs: np.ndarray, cell_range: float,
           k: int) -> Validation:
    """Split the fit steps (never the samples of one step) into k folds; predict each from the others."""
    steps = np.asarray(steps)
    numbers = np.unique(steps[steps > 0])  # the tare (step 0) stays in every training set
    k = min(k, len(numbers))
    method = f"k-fold over steps (k = {k})"
    if k < 2:
        return Validation(method, None, None, None, "fewer than two loaded steps to fold")
    fold_of = {int(s): i % k for i, s in enumerate(numbers)}
    fold = np.array([fold_of.get(int(s), -1) for s in steps])
    res, where = [], []
    for i in range(k):
        train, test = fold != i, fold == i
        step_loads = np.unique(np.column_stack((steps[train], wrenches[train])), axis=0)[:, 1:]
        missing = unexcited_directions(step_loads, fs)
        if missing:
            return Validation(method, None, None, None,
                              f"fold {i + 1} of {k}: without its steps {'; '.join(missing)}; "
                              "mark some steps `validation: true` instead")
        fit = fit_calibration(wrenches[train], forces[train], fs, cell_range)
        res.append(apply(fit.matrix, fit.bias, forces[test]) - wrenches[test])
        where.append(steps[test])
    e, at = np.vstack(res), np.concatenate(where)
    return Validation(method, residual_figures(e, fs, 0), e, at)
