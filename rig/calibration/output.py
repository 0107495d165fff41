"""The calibration YAML that rig.devices.calibration loads, and the record of it a run keeps.

matrix and bias are what the DAQ device applies (wrench = matrix @ forces + bias, forces in N after
ChannelScale and sensor.zero_offsets); the other keys say where they came from and how good they are.
"""

from __future__ import annotations

import datetime as _dt
from pathlib import Path

import numpy as np
import yaml

from rig.config.sensor import SensorConfig
from rig.sensor.channels import ChannelScale
from rig.sensor.equations import WRENCH_AXES, WRENCH_UNITS

from .analysis import Result
from .plan import LoadPlan


def _tidy(x: object, sig: int = 6) -> object:
    """Floats to `sig` significant figures, recursively: a report, not a store of every digit."""
    if isinstance(x, dict):
        return {k: _tidy(v, sig) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_tidy(v, sig) for v in x]
    if isinstance(x, float | np.floating):
        return float(f"{float(x):.{sig}g}")
    return x


def _axes(v: np.ndarray) -> dict[str, float]:
    return {a: float(x) for a, x in zip(WRENCH_AXES, v, strict=True)}


def _rows(m: np.ndarray, sig: int) -> list[list[float]]:
    return [[float(f"{x:.{sig}g}") for x in row] for row in np.asarray(m)]


def calibration_document(result: Result, plan: LoadPlan, sensor: SensorConfig, sensor_id: str) -> dict:
    fit, cmp, v = result.fit, result.comparison, result.validation
    validation = {"method": v.method}
    if v.figures is not None:
        validation |= v.figures.as_dict()
    if v.note:
        validation["note"] = v.note
    return {
        "matrix": _rows(fit.matrix, 12),
        "bias": [float(f"{x:.12g}") for x in fit.bias],
        "note": f"rig calibrate, plan {plan.name!r}, {len(plan.steps)} steps",
        "units": {
            "forces": "N, differential F1..F6 after ChannelScale and sensor.zero_offsets",
            "wrench": dict(zip(WRENCH_AXES, WRENCH_UNITS, strict=True)),
            "matrix": "row i: unit of wrench axis i per N",
        },
        "date": _dt.datetime.now().astimezone().isoformat(timespec="seconds"),
        "sensor_id": sensor_id,
        "plan": {"name": plan.name, "file": plan.source, "steps": len(plan.steps),
                 "validation_steps": len(plan.validation_steps)},
        "conversion": {"newton_per_count": ChannelScale.from_config(sensor).newton_per_count,
                       "zero_offsets": list(sensor.zero_offsets), "d1": sensor.d1, "d2": sensor.d2},
        "quality": _tidy({
            "full_scale": _axes(result.fs),
            "design_condition": fit.design_condition,
            "matrix_condition_scaled": fit.matrix_condition,
            "fit": result.fit_figures.as_dict(),
            "validation": validation,
            "matrix_std": fit.matrix_std.tolist(),
            "bias_std": fit.bias_std.tolist(),
            "channel_noise_std": fit.channel_std.tolist(),
            "tare": {"samples": result.tare.samples, "mean": result.tare.mean.tolist(),
                     "std": result.tare.std.tolist()},
            "rejected_samples": {f"step {k}": n for k, n in sorted(result.rejected.items())},
            "nominal": {
                "deviation_pct_fs": cmp.deviation_pct.tolist(),
                "crosstalk_pct_fs": _axes(np.abs(cmp.crosstalk_pct).max(axis=1)),
                "gain_error_pct": _axes(cmp.gain_error_pct),
            },
        }),
    }


def write_calibration(path: str | Path, document: dict) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    text = "# written by `rig calibrate`; load it with sensor.calibration in the rig config\n"
    body = yaml.safe_dump(document, sort_keys=False, allow_unicode=True, width=120, default_flow_style=None)
    p.write_text(text + body,
                 encoding="utf-8")
    return p
