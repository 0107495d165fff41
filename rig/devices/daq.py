"""The force-sensor DAQ as the host reads it: six raw ADC counts -> differential forces -> wrench.

Forces come from rig.sensor.channels.ChannelScale minus sensor.zero_offsets; the wrench from
rig.sensor.equations.nominal_matrix (eqs. 15-26) or, when sensor.calibration names a file, from its
matrix and bias. A channel at an ADC limit no longer measures the force, so one saturated channel makes
all six wrench outputs invalid (every axis mixes several channels).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rig.config.sensor import SensorConfig
from rig.sensor.channels import ChannelScale
from rig.sensor.equations import nominal_matrix

from .calibration import Calibration, load_calibration


class DaqReading(NamedTuple):
    """One conversion (a tuple: made every cycle, ~2 µs cheaper than a frozen dataclass)."""

    counts: np.ndarray  # (6,) int, raw ADC codes
    forces: np.ndarray  # (6,) N, differential forces F1..F6 after zero offsets
    wrench: np.ndarray  # (6,) [Fx, Fy, Fz, Mx, My, Mz], N and N·m
    saturated: np.ndarray  # (6,) bool
    valid: bool


_NOT_SATURATED = np.zeros(6, dtype=bool)
_NOT_SATURATED.setflags(write=False)


class ForceSensorDaq:
    def __init__(self, cfg: SensorConfig, calibration: Calibration | None = None) -> None:
        self.scale = ChannelScale.from_config(cfg)
        self.zero_offsets = np.asarray(cfg.zero_offsets, dtype=float)
        if calibration is None and cfg.calibration is not None:
            calibration = load_calibration(cfg.calibration)
        self.calibration = calibration
        if calibration is None:
            self.matrix, self.bias = nominal_matrix(cfg.d1, cfg.d2), np.zeros(6)
        else:
            self.matrix, self.bias = calibration.matrix, calibration.bias
        # The same numbers as plain floats for convert(): each wrench row with its bias.
        self._offsets = tuple(float(v) for v in self.zero_offsets)
        matrix, bias = np.asarray(self.matrix, dtype=float), np.asarray(self.bias, dtype=float)
        self._rows = tuple((tuple(row), b) for row, b in zip(matrix.tolist(), bias.tolist(), strict=True))

    def convert(self, counts: np.ndarray, flags: np.ndarray | None = None) -> DaqReading:
        """Counts (and the node's own saturation flags, if any) -> one reading; arrays are read-only.

        Six channels and a 6x6 matrix: the arithmetic in plain floats, where a numpy call costs more than
        the sums (the HAL converts every cycle); numpy only to hand out the arrays."""
        scale = self.scale
        # The common case, every code strictly inside the rails and no flag set: one shared all-False array.
        inside = scale.min_count < min(counts) and max(counts) < scale.max_count
        if inside and (flags is None or not any(flags)):
            sat, valid = _NOT_SATURATED, True
        else:
            sat = scale.saturated(np.asarray(counts))
            if flags is not None:
                sat |= np.asarray(flags, dtype=bool)
            sat.setflags(write=False)
            valid = not sat.any()
        npc = scale.newton_per_count
        forces = [c * npc - off for c, off in zip(counts, self._offsets, strict=True)]
        f1, f2, f3, f4, f5, f6 = forces
        wrench = [m1 * f1 + m2 * f2 + m3 * f3 + m4 * f4 + m5 * f5 + m6 * f6 + b
                  for (m1, m2, m3, m4, m5, m6), b in self._rows]
        return DaqReading(_frozen(np.array(counts, dtype=np.int64)), _frozen(np.array(forces, dtype=float)),
                          _frozen(np.array(wrench, dtype=float)), sat, valid)


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a
