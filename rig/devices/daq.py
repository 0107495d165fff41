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
    """One conversion (a tuple: made every cycle, cheaper than a frozen dataclass)."""

    counts: np.ndarray  # (6,) int, raw ADC codes
    forces: np.ndarray  # (6,) N, differential forces F1..F6 after zero offsets
    wrench: np.ndarray  # (6,) [Fx, Fy, Fz, Mx, My, Mz], N and N·m
    saturated: np.ndarray  # (6,) bool
    valid: bool


NOT_SATURATED = np.zeros(6, dtype=bool)  # the one all-False array every unsaturated reading shares
NOT_SATURATED.setflags(write=False)


def wrench_of(rows: tuple, f: list[float]) -> list[float]:
    """matrix @ f + bias with rows = ((matrix row, bias), ...): each row summed in index order, the bias
    added last. One fixed order, which the compiled HAL (rig/csrc/hal.c) shares: numpy's `@` hands a 6x6
    product to BLAS, whose SIMD blocks and fused multiply-adds sum in an order of the CPU's kernel."""
    f0, f1, f2, f3, f4, f5 = f
    return [m0 * f0 + m1 * f1 + m2 * f2 + m3 * f3 + m4 * f4 + m5 * f5 + b
            for (m0, m1, m2, m3, m4, m5), b in rows]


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
        self._newton_per_count = np.full(6, self.scale.newton_per_count)
        self._rows = tuple(zip(map(tuple, np.asarray(self.matrix, dtype=float).tolist()),
                               np.asarray(self.bias, dtype=float).tolist(), strict=True))

    def convert(self, counts: np.ndarray, flags: np.ndarray | None = None) -> DaqReading:
        """Counts (and the node's own saturation flags, if any) -> one reading; arrays are read-only."""
        c = np.array(counts, dtype=np.int64)  # a copy: it is frozen below
        c.setflags(write=False)
        scale = self.scale
        # The common case, every code strictly inside the rails and no flag set: one shared all-False array
        # instead of four numpy calls (the HAL converts every cycle).
        inside = scale.min_count < min(counts) and max(counts) < scale.max_count
        if inside and (flags is None or not any(flags)):
            sat = NOT_SATURATED
        else:
            sat = scale.saturated(c)
            if flags is not None and any(flags):
                sat |= np.array(flags, dtype=bool)
            sat.setflags(write=False)
        forces = np.array(counts, dtype=float)  # ChannelScale.to_force, in place ...
        forces *= self._newton_per_count  # ... by an array: a Python scalar operand costs more here
        forces -= self.zero_offsets
        wrench = np.array(wrench_of(self._rows, forces.tolist()))
        forces.setflags(write=False)
        wrench.setflags(write=False)
        return DaqReading(c, forces, wrench, sat, sat is NOT_SATURATED or not any(sat.tolist()))
