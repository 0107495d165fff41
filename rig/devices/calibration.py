"""A force-sensor calibration file: wrench = matrix @ forces + bias, replacing the nominal eqs. (15)-(26).

`forces` are the six differential forces the DAQ reports (after ChannelScale and sensor.zero_offsets), so
a calibration tool fits on exactly the quantity the driver then feeds it. The file is YAML:

    matrix: [[...6 numbers...], ... 6 rows]   # N or N·m per N
    bias: [6 numbers]                          # N, N, N, N·m, N·m, N·m
    note: "optional free text"
    units, date, sensor_id, plan, conversion, quality   # optional, written by `rig calibrate`, not read
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rig.errors import RigError
from rig.yamlfile import read_yaml

INFO_KEYS = {"units", "date", "sensor_id", "plan", "conversion", "quality"}  # rig calibrate's report


class CalibrationError(RigError):
    """A calibration file that cannot be used; the message names the file and the key."""


@dataclass(frozen=True)
class Calibration:
    matrix: np.ndarray  # (6, 6)
    bias: np.ndarray  # (6,)
    source: str


def _numbers(path: Path, key: str, value: object, n: int) -> list[float]:
    if not isinstance(value, list | tuple) or len(value) != n:
        got = f"{len(value)} entries" if isinstance(value, list | tuple) else type(value).__name__
        raise CalibrationError(f"{path}: {key}: expected a list of {n} numbers, got {got}")
    out = []
    for i, v in enumerate(value):
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise CalibrationError(f"{path}: {key}[{i}]: expected a finite number, got {v!r}")
        out.append(float(v))
    return out


def load_calibration(path: str | Path) -> Calibration:
    """Read and validate a calibration YAML (a relative path is taken from the working directory)."""
    p = Path(path)
    data = read_yaml(p, "sensor calibration", CalibrationError)
    if not isinstance(data, dict):
        raise CalibrationError(
            f"{p}: expected a mapping with keys matrix and bias, got {type(data).__name__}"
        )
    unknown = sorted(set(data) - {"matrix", "bias", "note"} - INFO_KEYS)
    if unknown:
        raise CalibrationError(f"{p}: unknown key(s) {unknown}; expected matrix, bias and optionally note")
    for key in ("matrix", "bias"):
        if key not in data:
            raise CalibrationError(f"{p}: missing key {key!r}")
    rows = data["matrix"]
    if not isinstance(rows, list) or len(rows) != 6:
        got = f"{len(rows)} rows" if isinstance(rows, list) else type(rows).__name__
        raise CalibrationError(f"{p}: matrix: expected 6 rows of 6 numbers, got {got}")
    matrix = np.array([_numbers(p, f"matrix[{i}]", row, 6) for i, row in enumerate(rows)])
    if np.linalg.matrix_rank(matrix) < 6:
        raise CalibrationError(f"{p}: matrix is singular: it cannot map six forces to six wrench axes")
    bias = np.array(_numbers(p, "bias", data["bias"], 6))
    matrix.setflags(write=False)
    bias.setflags(write=False)
    return Calibration(matrix, bias, str(p))
