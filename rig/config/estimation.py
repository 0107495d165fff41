"""Which velocity estimator turns encoder angles into q-dot (Section 7: 'differentiation and filtering')."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from .base import Section


class EstimationConfig(Section):
    method: Literal["backward", "butterworth", "savgol", "tracking", "levant"] = "tracking"
    cutoff_hz: float = Field(50.0, gt=0, description="butterworth: low-pass cut-off")
    order: int = Field(2, ge=1, le=8, description="butterworth: filter order")
    window: int = Field(15, ge=3, description="savgol: samples in the causal fit")
    polyorder: int = Field(2, ge=1, description="savgol: polynomial degree")
    bandwidth_hz: float = Field(40.0, gt=0, description="tracking observer bandwidth")
    levant_lipschitz: float = Field(50.0, gt=0, description="levant: bound on |d2q/dt2|, rad/s²")
