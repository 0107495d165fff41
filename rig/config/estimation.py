"""Which velocity estimator turns encoder angles into q-dot (Section 7: 'differentiation and filtering').

One sub-section per method keeps each method's settings next to each other and lets a config switch
methods by changing `method` alone. The default and its settings come from bench/velocity.py.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from .base import Section

EstimatorName = Literal["backward", "butterworth", "savgol", "tracking", "levant"]


class ButterworthConfig(Section):
    """Backward difference, then a causal Butterworth low-pass."""

    cutoff_hz: float = Field(100.0, gt=0, description="-3 dB cut-off; must lie below the Nyquist rate")
    order: int = Field(2, ge=1, le=8, description="filter order")


class SavgolConfig(Section):
    """Least-squares polynomial through the last `window` samples, differentiated at the newest one."""

    window: int = Field(25, ge=2, description="samples in the causal fit")
    polyorder: int = Field(2, ge=1, description="polynomial degree; exact for motions up to this degree")

    @model_validator(mode="after")
    def _fits(self) -> SavgolConfig:
        if self.polyorder >= self.window:
            raise ValueError(
                f"polyorder {self.polyorder} needs a window of more than {self.polyorder} samples"
            )
        return self


class TrackingConfig(Section):
    """Tracking observer (PLL) with all its poles at the bandwidth: critically damped, as ODrive and moteus.

    order 2 tracks position and velocity (type 2: lags a ramp in velocity by 2/bandwidth);
    order 3 adds acceleration (type 3: no lag for a constant acceleration).
    """

    order: Literal[2, 3] = 3
    bandwidth_hz: float = Field(50.0, gt=0, description="the observer's poles, at -2 pi bandwidth_hz")


class LevantConfig(Section):
    """Levant's first-order robust exact differentiator (super-twisting)."""

    lipschitz: float = Field(5.0, gt=0, description="rad/s², bound on |d²q/dt²| it can follow")
    lambda0: float = Field(1.1, gt=0, description="gain of the sign term (Levant's 1.1)")
    lambda1: float = Field(1.5, gt=0, description="gain of the square-root term (Levant's 1.5)")


class EstimationConfig(Section):
    method: EstimatorName = "tracking"
    rest_window_s: float = Field(
        0.05, ge=0, description="s a count must stay put before the joint reads exactly 0 rad/s; 0: never"
    )
    rest_tolerance_counts: float = Field(
        0.5, gt=0, description="counts of movement still taken as 'put'; 0.5 = the same count"
    )
    max_gap_periods: float = Field(
        20.0, ge=2, description="a sample interval longer than this many periods is an error (reset instead)"
    )
    butterworth: ButterworthConfig = ButterworthConfig()
    savgol: SavgolConfig = SavgolConfig()
    tracking: TrackingConfig = TrackingConfig()
    levant: LevantConfig = LevantConfig()
