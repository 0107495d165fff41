"""The simulated DAQ's load cells: what makes the simulated sensor imperfect like a real one."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field, model_validator

from .base import Section

Fraction = Annotated[float, Field(ge=-1.0, le=1.0)]  # -1 is a dead channel
Row6 = tuple[Fraction, Fraction, Fraction, Fraction, Fraction, Fraction]


class SensorTruthConfig(Section):
    """How the simulated sensor really maps the wrench: the channels read T @ inv(N) @ W, not inv(N) @ W.

    T = diag(1 + gain_errors) + crosstalk (sim_backend/sensor_truth.py): per-channel gain errors and a
    cross-talk matrix, the imperfections that `rig calibrate` must find. The default is the nominal sensor;
    a gain error of -1 is a dead channel (a broken INA or cell wire).
    """

    gain_errors: Row6 = Field((0.0,) * 6, description="fraction per channel F1..F6 (0.02: reads 2 % high)")
    crosstalk: tuple[Row6, Row6, Row6, Row6, Row6, Row6] = Field(
        ((0.0,) * 6,) * 6, description="row i, column j: fraction of F_j's force that channel i also reads"
    )

    @model_validator(mode="after")
    def _usable(self) -> SensorTruthConfig:
        for i, row in enumerate(self.crosstalk):
            if row[i] != 0.0:
                raise ValueError(f"crosstalk[{i}][{i}] is {row[i]}: a channel's own gain goes in gain_errors")
        return self


class SimSensorConfig(Section):
    """Each of the 12 cells of Section 6 sits at a preload; it reads preload +- half the pair's force.

    A one-axis cell reads only compression (0..cell_range), so the pairs of Fig. 4 are mounted against a
    preload: F_A = P + F/2, F_B = P - F/2 keeps both cells in range for |F| up to 2 P.
    """

    preload: float = Field(7.35, ge=0, le=1e4, description="N, compression of each cell at zero load")
    noise_std: float = Field(0.005, ge=0, le=1e4, description="N, white noise per cell per sample")
    offset_std: float = Field(
        0.02, ge=0, le=1e4, description="N, spread of each cell's fixed offset (drawn once)"
    )
    truth: SensorTruthConfig = SensorTruthConfig()
