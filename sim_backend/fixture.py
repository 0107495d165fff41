"""A simulated calibration fixture: the sensor off the arm, loaded by known wrenches instead of the rule.

`Fixture(sim)` takes the place of the DAQ node's load-cell chain input: from then on every DAQ sample
measures the fixture's applied wrench (through the sensor's true map, noise and ADC, unchanged) rather
than the plant's contact wrench. A freshly hung load may swing: the wrench then carries a decaying
oscillation, W (1 + swing e^(-t/tau) sin(2 pi f t)), t counted in DAQ samples, so it stays deterministic.
`operator()` is a prompt function for rig.calibration.session: it applies each step's load when asked.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np


class Fixture:
    def __init__(self, sim: Any, *, swing: float = 0.05, swing_tau_s: float = 0.02, swing_hz: float = 2.0,
                 echo: Callable[[str], None] | None = None) -> None:
        """`sim`: an attachment from sim_backend.attach (has .rig and .lock), already started."""
        self._sim = sim
        self._daq = sim.rig.daq
        self._chain = self._daq.chain
        self._period = sim.rig.period
        self.swing, self.swing_tau_s, self.swing_hz = swing, swing_tau_s, swing_hz
        self.echo = echo
        self.wrench = np.zeros(6)
        self._since = 0  # DAQ samples since the load was hung
        with sim.lock:
            self._daq.chain = self  # the node now samples through sample() below

    def sample(self, wrench: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What the DAQ node calls on every SYNC; the plant's wrench is ignored, the fixture's is applied."""
        t = self._since * self._period
        self._since += 1
        w = self.wrench
        if self.swing:
            decay = math.exp(-t / self.swing_tau_s)
            w = w * (1.0 + self.swing * decay * math.sin(2 * math.pi * self.swing_hz * t))
        return self._chain.sample(w)

    @property
    def offsets(self) -> np.ndarray:
        """The cells' fixed offsets (2, 6) of the chain underneath, for tests that know the truth."""
        return self._chain.offsets

    def apply(self, wrench: np.ndarray) -> None:
        """Hang a new load (N and N·m, sensor frame); it starts to swing if swing is set."""
        w = np.array(wrench, dtype=float)
        with self._sim.lock:
            if not np.array_equal(w, self.wrench):
                self._since = 0
            self.wrench = w

    def operator(self) -> Callable[[str, Any], str]:
        """A prompt function that does what it is asked (applies step.wrench) and presses Enter."""

        def prompt(text: str, step: Any) -> str:
            if self.echo is not None:
                self.echo(f"{text} [simulated fixture: applied]")
            self.apply(step.wrench)
            return ""

        return prompt

    def close(self) -> None:
        """Put the sensor back on the arm."""
        with self._sim.lock:
            self._daq.chain = self._chain
