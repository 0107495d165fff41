"""The calibration's figures as text for the terminal: one table per data set, one line per axis."""

from __future__ import annotations

import numpy as np

from rig.sensor.equations import WRENCH_AXES, WRENCH_UNITS

from .analysis import Result
from .quality import AxisFigures


def _table(title: str, f: AxisFigures) -> list[str]:
    lines = [f"{title} ({f.samples} samples)",
             f"  {'axis':<4} {'FS':>9} {'RMS':>10} {'max':>10} {'U95':>10}  {'RMS %FS':>8} {'max %FS':>8} "
             f"{'U95 %FS':>8}"]
    for i, (a, u) in enumerate(zip(WRENCH_AXES, WRENCH_UNITS, strict=True)):
        lines.append(f"  {a:<4} {f.fs[i]:>9.4g} {f.rms[i]:>10.3g} {f.max[i]:>10.3g} {f.u95[i]:>10.3g}  "
                     f"{f.pct(f.rms)[i]:>8.3f} {f.pct(f.max)[i]:>8.3f} {f.pct(f.u95)[i]:>8.3f}   {u}")
    return lines


def format_report(result: Result) -> str:
    fit, cmp, v = result.fit, result.comparison, result.validation
    t = result.tare
    lines = ["tare (N):  mean " + " ".join(f"{x:+.4f}" for x in t.mean),
             "           std  " + " ".join(f"{x:.4f}" for x in t.std) + f"   ({t.samples} samples)",
             f"design condition number {fit.design_condition:.3g}; fitted matrix, scaled: "
             f"{fit.matrix_condition:.3g} (nominal 1.22)"]
    if result.rejected:
        lines.append("rejected near the ADC limits: "
                     + ", ".join(f"step {k}: {n}" for k, n in sorted(result.rejected.items())))
    lines += _table("fit residuals", result.fit_figures)
    if v.figures is not None:
        lines += _table(f"validation, {v.method}", v.figures)
    else:
        lines.append(f"validation, {v.method}: not available: {v.note}")
    worst = np.abs(cmp.crosstalk_pct).argmax(axis=1)
    lines.append("against the nominal eqs. (15)-(26):")
    for i, a in enumerate(WRENCH_AXES):
        lines.append(f"  {a:<3} gain error {cmp.gain_error_pct[i]:+7.3f} %   largest cross-talk "
                     f"{cmp.crosstalk_pct[i, worst[i]]:+7.3f} % FS from {WRENCH_AXES[worst[i]]}   "
                     f"largest element deviation {np.abs(cmp.deviation_pct[i]).max():.3f} % FS")
    return "\n".join(lines)
