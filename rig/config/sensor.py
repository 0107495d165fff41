"""The force/moment sensor of Section 6 and its DAQ: geometry, load cells, INA, ADC (Table 1)."""

from __future__ import annotations

from pydantic import Field, model_validator

from .base import Section


class SensorConfig(Section):
    node_id: int = Field(ge=1, le=31, description="CAN node id of the DAQ")
    d1: float = Field(gt=0, le=1.0, description="m, side of the triangle of pairs 1-3 (eqs. 18-20)")
    d2: float = Field(gt=0, le=1.0, description="m, side of the triangle of pairs 4-6 (eqs. 24-26)")
    cell_range: float = Field(14.7, gt=0, le=1e4, description="N, one load cell's full scale (Table 1)")
    cell_sensitivity: float = Field(gt=0, le=1.0, description="V/N at a cell's output, before the INA")
    ina_gain: float = Field(gt=0, le=1e6, description="the INA's k in F_I = k F_IA - k F_IB")
    adc_bits: int = Field(16, ge=8, le=16)
    adc_range_v: float = Field(10.0, gt=0, le=100.0, description="bipolar ADC input range, ±V")
    zero_offsets: tuple[float, float, float, float, float, float] = Field(
        (0.0,) * 6, description="N, per differential channel, subtracted after scaling; within +-cell_range"
    )
    calibration: str | None = Field(
        None, min_length=1, max_length=4096, description="path of a calibration YAML (rig calibrate)"
    )

    @model_validator(mode="after")
    def _offsets(self) -> SensorConfig:
        for i, v in enumerate(self.zero_offsets):
            if abs(v) > self.cell_range:
                raise ValueError(f"zero_offsets.{i}: {v} N is beyond the channel's range "
                                 f"+-{self.cell_range} N (cell_range)")
        return self
