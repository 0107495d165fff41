"""One DAQ channel: differential force -> INA -> ADC counts, and back.

The INA forms F_I = k F_IA - k F_IB (Section 6.2) in volts: V = k * s * (F_A - F_B), s the cell's
sensitivity in V/N. A bipolar ADC of `bits` over +-range_v has lsb = range_v / 2**(bits-1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rig.config.sensor import SensorConfig


@dataclass(frozen=True)
class ChannelScale:
    newton_per_count: float
    min_count: int
    max_count: int

    @classmethod
    def from_config(cls, cfg: SensorConfig) -> ChannelScale:
        lsb_v = cfg.adc_range_v / 2 ** (cfg.adc_bits - 1)
        return cls(
            newton_per_count=lsb_v / (cfg.ina_gain * cfg.cell_sensitivity),
            min_count=-(2 ** (cfg.adc_bits - 1)),
            max_count=2 ** (cfg.adc_bits - 1) - 1,
        )

    def to_force(self, counts: np.ndarray) -> np.ndarray:
        """Raw counts -> differential force in N (before zero offsets)."""
        return np.asarray(counts, dtype=float) * self.newton_per_count

    def code(self, force: float) -> tuple[int, bool]:
        """One differential force in N -> (the ADC's code: nearest, half to even, clipped to its codes;
        saturated: the code sits at a rail). Plain floats: the simulated DAQ runs it six times a SYNC."""
        raw = round(force / self.newton_per_count)
        if raw <= self.min_count:
            return self.min_count, True
        if raw >= self.max_count:
            return self.max_count, True
        return raw, False

    def to_counts(self, force: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Differential forces in N -> (counts clipped to the ADC codes, saturated flags), each as `code`."""
        f = np.asarray(force, dtype=float)
        pairs = [self.code(v) for v in f.ravel().tolist()]
        counts = np.array([c for c, _ in pairs], dtype=np.int64).reshape(f.shape)
        return counts, np.array([s for _, s in pairs], dtype=bool).reshape(f.shape)

    def saturated(self, counts: np.ndarray) -> np.ndarray:
        c = np.asarray(counts)
        return (c <= self.min_count) | (c >= self.max_count)
