"""τd of Section 7.1: per joint A_i exp(−(t − td)²/(2μ²)) sin(2π f_i t), zero before the onset t_i.

The paper prints the amplitude as "0,01" but says τd peaks near 64 % of the nominal torque and Fig. 9 spans
±0.15 N·m: the config's 0.1 N·m follows the text; centre td and width μ are not given (2 s and 1/3 s
start the window near 1 s).
"""

from __future__ import annotations

import math

import numpy as np

from rig.config import RigConfig


class Disturbance:
    """τd(t) (n,), N·m."""

    def __init__(
        self,
        amplitudes: tuple[float, ...],
        frequencies_hz: tuple[float, ...],
        centre: float,
        width: float,
        onset: float,
        enabled: bool = True,
    ) -> None:
        if len(amplitudes) != len(frequencies_hz):
            raise ValueError(f"{len(amplitudes)} amplitudes but {len(frequencies_hz)} frequencies")
        if width <= 0:
            raise ValueError(f"width must be > 0 s, got {width}")
        self.n = len(amplitudes)
        self.amplitudes = tuple(float(a) for a in amplitudes)
        omegas = (2.0 * math.pi * float(f) for f in frequencies_hz)
        self._terms = tuple(zip(self.amplitudes, omegas, strict=True))
        self.centre = float(centre)
        self.width = float(width)
        self.onset = float(onset)
        self.enabled = bool(enabled)
        self._inv_2mu2 = 1.0 / (2.0 * self.width * self.width)
        self._zeros = (0.0,) * self.n
        # the 3-link arm's three joints written out (the plant calls values twice a substep)
        self._three = self._terms[0] + self._terms[1] + self._terms[2] if self.n == 3 else None

    @classmethod
    def from_config(cls, cfg: RigConfig, *, enabled: bool | None = None) -> Disturbance:
        d = cfg.task.disturbance
        on = d.enabled if enabled is None else enabled
        return cls(d.amplitudes, d.frequencies_hz, d.centre, d.width, d.onset, on)

    def c_params(self) -> dict[str, float | bool | tuple[float, ...]]:
        """The constants `values` computes with: per joint A_i and ω_i = 2π f_i, td, 1/(2μ²), the onset."""
        return {"enabled": self.enabled, "amplitudes": self.amplitudes,
                "omegas": tuple(w for _, w in self._terms), "centre": self.centre,
                "inv_2mu2": self._inv_2mu2, "onset": self.onset}

    origin = 0.0  # s: the simulated rig times τd from here (its drives' last enable: the run's t = 0)

    def values(self, t: float) -> tuple[float, ...]:
        """τd(t − origin) as floats (the plant's integrator calls this at every stage)."""
        t = t - self.origin
        if not self.enabled or t < self.onset:
            return self._zeros
        dt = t - self.centre
        env = math.exp(-dt * dt * self._inv_2mu2)
        sin = math.sin
        if self._three is not None:
            a1, w1, a2, w2, a3, w3 = self._three
            return a1 * env * sin(w1 * t), a2 * env * sin(w2 * t), a3 * env * sin(w3 * t)
        return tuple([a * env * sin(w * t) for a, w in self._terms])

    def __call__(self, t: float) -> np.ndarray:
        return np.array(self.values(t))
