"""The calibration YAML that rig.devices.calibration loads, and the record of it a run keeps.

matrix and bias are what the DAQ device applies (wrench = matrix @ forces + bias, forces in N after
ChannelScale and sensor.zero_offsets); the other keys say where they came from and how good they are.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
from pathlib import Path

import numpy as np
import yaml

from rig.config.sensor import SensorConfig
from rig.sensor.channels import ChannelScale
from rig.sensor.equations import WRENCH_AXES, WRENCH_UNITS

from .analysis import Result
from .plan import LoadPlan


def _axes(v: np.ndarray) -> dict[str, float]:
    return {a: float(x) for a, x in zip(WRENCH_AXES, v, strict=True)}


def _rows(m: np.ndarray, sig: int = 10) -> list[list[float]]:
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
        "quality": {
            "full_scale": _axes(result.fs),
            "design_condition": fit.design_condition,
            "matrix_condition_scaled": fit.matrix_condition,
            "fit": result.fit_figures.as_dict(),
            "validation": validation,
            "matrix_std": _rows(fit.matrix_std, 4),
            "bias_std": [float(f"{x:.4g}") for x in fit.bias_std],
            "channel_noise_std": [float(f"{x:.4g}") for x in fit.channel_std],
            "tare": {"samples": result.tare.samples, "mean": [float(f"{x:.6g}") for x in result.tare.mean],
                     "std": [float(f"{x:.4g}") for x in result.tare.std]},
            "rejected_samples": {f"step {k}": n for k, n in sorted(result.rejected.items())},
            "nominal": {
                "deviation_pct_fs": _rows(cmp.deviation_pct, 4),
                "crosstalk_pct_fs": _axes(np.abs(cmp.crosstalk_pct).max(axis=1)),
                "gain_error_pct": _axes(cmp.gain_error_pct),
            },
        },
    }


def write_calibration(path: str | Path, document: dict) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    text = "# written by `rig calibrate`; load it with sensor.calibration in the rig config\n"
    p.write_text(text + yaml.safe_dump(document, sort_keys=False, allow_unicode=True, width=120),
                 encoding="utf-8")
    return p


def file_record(path: str | Path | None) -> dict | None:
    """{path, sha256} of a calibration file, for a run's meta.yaml (None when none is configured)."""
    if path is None:
        return None
    p = Path(path)
    try:
        digest = hashlib.sha256(p.read_bytes()).hexdigest()
    except OSError as exc:
        return {"path": str(p.resolve()), "sha256": None, "error": exc.strerror}
    return {"path": str(p.resolve()), "sha256": digest}
