"""The simulated sensor as it really is: nominal geometry, then per-channel gain errors and cross-talk.

A real sensor's six pairs do not produce exactly inv(N) @ W (N of eqs. (15)-(26)): each INA gain and
cell sensitivity is off by some per cent, and a force on one pair leaks into its neighbours through the
structure. Channel-side, that is F = T @ inv(N) @ W with T = diag(1 + gain_errors) + crosstalk
(plant.sensor.truth). The default T is the identity, so the rest of the simulation is unchanged.
"""

from __future__ import annotations

import numpy as np

from rig.config.sensor import SensorConfig
from rig.config.sim import SensorTruthConfig
from rig.sensor.equations import nominal_matrix


def truth_matrix(truth: SensorTruthConfig) -> np.ndarray:
    """T (6, 6): what each channel reads per N of the differential force the nominal geometry predicts."""
    return np.diag(1.0 + np.asarray(truth.gain_errors)) + np.asarray(truth.crosstalk, dtype=float)


def true_forward(sensor: SensorConfig, truth: SensorTruthConfig) -> np.ndarray:
    """A (6, 6) with F = A @ W: the map a calibration should find, inv(A) being the ideal matrix."""
    return truth_matrix(truth) @ np.linalg.inv(nominal_matrix(sensor.d1, sensor.d2))
