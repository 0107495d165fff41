"""metrics.json of a run: Table 4's indices and the loop's health, from the record kept in memory."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from rig.model.constraint import LineConstraint
from rig.model.indices import performance_indices


def percentile(a: np.ndarray, p: float) -> float:
    """np.percentile(a, p)'s value, its default 'linear' method step for step (virtual index, lerp from
    the nearer end), NaN if any is NaN: without numpy's first call importing numpy.ma (~40 ms, a tenth of
    a whole run's budget). tests/experiment/test_metrics.py holds it to numpy's bits."""
    n = a.size
    if n == 0 or np.isnan(a).any():
        return float("nan")
    q = p / 100
    virtual = (n - 1) * q  # Hyndman & Fan's type 7
    if virtual >= n - 1:
        return float(a.max())
    if virtual < 0:
        return float(a.min())
    lo = math.floor(virtual)
    gamma = virtual - lo
    part = np.partition(a, [lo, lo + 1])
    below, above = float(part[lo]), float(part[lo + 1])
    diff = above - below
    return above - diff * (1 - gamma) if gamma >= 0.5 else below + diff * gamma


def median(a: np.ndarray) -> float:
    """np.median's value (the mean of the middle two, NaN if any is NaN), for the same reason."""
    n = a.size
    if n == 0 or np.isnan(a).any():
        return float("nan")
    middle = [(n - 1) // 2, n // 2]
    return float(np.mean(np.partition(a, middle)[middle]))


def run_metrics(names: Sequence[str], data: np.ndarray, n_joints: int,
                extra: Mapping[str, object] | None = None, constraint: LineConstraint | None = None) -> dict:
    """The indices over the cycles the controller ran (none before the first encoder reading), and
    compute time, lateness, frames and overruns over every recorded cycle.

    E[λ] of Table 4 is over λ = [Fx, Mz] as the sensor measures them (Section 7.1).
    """
    col = {name: data[:, j] for j, name in enumerate(names)}
    rows = len(data)
    out: dict = {"cycles": rows}
    if rows:
        late = col["late_us"]
        out.update({
            "compute_us_median": median(col["compute_us"]),
            "compute_us_p90": percentile(col["compute_us"], 90),
            "compute_us_p99": percentile(col["compute_us"], 99),
            "late_us_p50": percentile(late, 50),
            "late_us_p99": percentile(late, 99),
            "missing_frames": int(np.sum(col["missing"])),
            "stale_frames": int(np.sum(col["stale"])),
            "overruns": int(np.sum(col["overrun"])),
            "overrun_fraction": float(np.mean(col["overrun"])),
        })
    out.update(extra or {})
    if rows < 2:
        return out
    stack = lambda prefix: np.column_stack([col[f"{prefix}{i}"] for i in range(1, n_joints + 1)])  # noqa: E731
    q, qd, tau = stack("q"), stack("qd"), stack("tau")
    lam = np.column_stack([col["Fx"], col["Mz"]])
    ran = np.isfinite(q).all(axis=1) & np.isfinite(qd).all(axis=1)
    if ran.sum() < 2:
        return out
    # with the rule, the tip's Cartesian error L2_cartesian_m beside the joint-space L2_rad
    return {**out, **performance_indices(col["t"][ran], q[ran], qd[ran], tau[ran], lam[ran], constraint)}
