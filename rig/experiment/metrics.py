"""metrics.json of a run: Table 4's indices and the loop's health, from the record kept in memory."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from rig.model.constraint import LineConstraint
from rig.model.indices import performance_indices


def _percentile(a: np.ndarray, p: float) -> float:
    return float(np.percentile(a, p)) if a.size else float("nan")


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
            "compute_us_median": float(np.median(col["compute_us"])),
            "compute_us_p90": _percentile(col["compute_us"], 90),
            "compute_us_p99": _percentile(col["compute_us"], 99),
            "late_us_p50": _percentile(late, 50),
            "late_us_p99": _percentile(late, 99),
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
