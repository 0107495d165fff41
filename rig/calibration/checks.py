"""What a plan must satisfy before anything is measured: loads in range, and a design that fixes the matrix.

The fit is linear in the known loads: channels F = A W + f0 (A 6x6, f0 6), so the design is the matrix
[W_k / FS, 1] over the fit samples, each axis scaled by its Table 1 full scale FS so that N and N·m weigh
alike. It determines A and f0 only if it has rank 7, i.e. the loads, less their mean, span all six axes.
"""

from __future__ import annotations

import numpy as np

from rig.config.sensor import SensorConfig
from rig.sensor.equations import WRENCH_AXES, WRENCH_UNITS, axis_ranges, nominal_matrix

from .errors import LoadOutOfRange, RankDeficientPlan
from .plan import LoadPlan, Step

RANK_TOL = 1e-9  # relative singular value below which a direction counts as not excited at all
MAX_DESIGN_CONDITION = 100.0  # see design_condition: a plan past this barely excites some direction


def full_scale(sensor: SensorConfig) -> np.ndarray:
    """Table 1: the range of each wrench axis, N and N·m."""
    return axis_ranges(sensor.d1, sensor.d2, sensor.cell_range)


def check_ranges(plan: LoadPlan, sensor: SensorConfig) -> None:
    """Refuse a step beyond an axis range of Table 1, or one that would overload a channel (nominal map)."""
    fs = full_scale(sensor)
    inverse = np.linalg.inv(nominal_matrix(sensor.d1, sensor.d2))  # eqs. (15)-(26) inverted
    for step in plan.steps:
        over = np.abs(step.wrench) > fs * (1 + 1e-12)
        if over.any():
            i = int(np.argmax(over))
            raise LoadOutOfRange(
                f"{plan.source}: {step.name}: {WRENCH_AXES[i]} = {step.wrench[i]:.4g} {WRENCH_UNITS[i]} "
                f"is beyond the sensor's range ±{fs[i]:.4g} {WRENCH_UNITS[i]} (Table 1)"
            )
        f = inverse @ step.wrench
        if (np.abs(f) > sensor.cell_range * (1 + 1e-12)).any():
            j = int(np.argmax(np.abs(f)))
            raise LoadOutOfRange(
                f"{plan.source}: {step.name}: channel F{j + 1} would carry {f[j]:.4g} N, beyond a pair's "
                f"range ±{sensor.cell_range:g} N (each axis is within Table 1, their combination is not)"
            )


def design_matrix(wrenches: np.ndarray, fs: np.ndarray) -> np.ndarray:
    """[W / FS, 1]: one row per sample (or step), seven columns."""
    w = np.atleast_2d(np.asarray(wrenches, dtype=float))
    return np.column_stack((w / fs, np.ones(len(w))))


def design_condition(wrenches: np.ndarray, fs: np.ndarray) -> float:
    """The 2-norm condition number of the scaled design: how much noise the fit may amplify."""
    return float(np.linalg.cond(design_matrix(wrenches, fs)))


def _describe(v: np.ndarray) -> str:
    v = v / v[np.argmax(np.abs(v))]
    if np.sum(np.abs(v) > 1e-3) == 1:
        return f"{WRENCH_AXES[int(np.argmax(np.abs(v)))]} is never varied"
    used = [(c, a) for c, a in zip(v, WRENCH_AXES, strict=True) if abs(c) > 1e-3]
    terms = " ".join(f"{'+' if c > 0 else '-'}{abs(c):.3g}·{a}/FS" for c, a in used)
    return f"{' and '.join(a for _, a in used)} only ever vary together ({terms} is the same in every load)"


def unexcited_directions(wrenches: np.ndarray, fs: np.ndarray) -> list[str]:
    """The wrench directions (in FS units) along which the loads never vary, in words."""
    w = np.atleast_2d(np.asarray(wrenches, dtype=float)) / fs
    centred = w - w.mean(axis=0)
    _, s, vt = np.linalg.svd(centred, full_matrices=True)
    s = np.concatenate((s, np.zeros(6 - len(s))))
    scale = max(float(s[0]), 1e-300)
    return [_describe(vt[k]) for k in range(6) if s[k] <= RANK_TOL * scale]


def fit_loads(plan: LoadPlan) -> tuple[np.ndarray, tuple[Step, ...]]:
    """The loads the fit uses: the tare (zero) and every non-validation step."""
    steps = plan.fit_steps
    return np.vstack([np.zeros(6)] + [s.wrench for s in steps]), steps


def check_design(plan: LoadPlan, sensor: SensorConfig, max_condition: float = MAX_DESIGN_CONDITION) -> float:
    """Refuse a plan whose fit loads cannot determine the matrix; return the design's condition number."""
    fs = full_scale(sensor)
    loads, steps = fit_loads(plan)
    missing = unexcited_directions(loads, fs)
    if missing:
        raise RankDeficientPlan(
            f"{plan.source}: the {len(steps)} fit steps (and the tare) cannot determine the 6x6 matrix: "
            + "; ".join(missing) + ". Add loads that vary it (validation steps do not count)"
        )
    cond = design_condition(loads, fs)
    if cond > max_condition:
        raise RankDeficientPlan(
            f"{plan.source}: the fit steps barely excite some direction: design condition number "
            f"{cond:.3g} > {max_condition:g}; add larger or more varied loads"
        )
    return cond
