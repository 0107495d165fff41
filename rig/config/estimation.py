"""Which velocity estimator turns encoder angles into q-dot (Section 7: 'differentiation and filtering').

One sub-section per method keeps each method's settings next to each other and lets a config switch
methods by changing `method` alone. The default method and its bandwidth are the best of
`bench/velocity.py --sweep` over its family of rig motions on the default encoder at 1 kHz
(docs/estimation.md); the other methods keep the settings an earlier sweep on Section 7 alone chose.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from .base import Section, one_of

EstimatorName = Literal["backward", "butterworth", "savgol", "tracking", "levant", "observer"]


class ButterworthConfig(Section):
    """Backward difference, then a causal Butterworth low-pass."""

    cutoff_hz: float = Field(150.0, gt=0, description="-3 dB cut-off; must lie below the Nyquist rate")
    order: int = Field(2, ge=1, le=8, description="filter order")


class SavgolConfig(Section):
    """Least-squares polynomial through the last window_s of samples, differentiated at the newest one.

    The window is in seconds so that a change of timing.rate_hz keeps the filter's time scale.
    """

    window_s: float = Field(
        0.030, gt=0, le=1.0, description="s spanned by the causal fit (rounded to samples)"
    )
    polyorder: int = Field(2, ge=1, le=5, description="degree; exact for motions up to this degree")

    def samples(self, rate_hz: float) -> int:
        """Samples in the fit at rate_hz: window_s rounded, at least polyorder + 2."""
        return max(self.polyorder + 2, round(self.window_s * rate_hz))


class TrackingConfig(Section):
    """Tracking observer (PLL) with all its poles at the bandwidth: critically damped, as ODrive and moteus.

    order 2 tracks position and velocity (type 2: lags a ramp in velocity by 2/bandwidth);
    order 3 adds acceleration (type 3: no lag for a constant acceleration).
    """

    order: one_of(2, 3) = 3
    bandwidth_hz: float = Field(30.0, gt=0, description="the observer's poles, at -2 pi bandwidth_hz")


class LevantConfig(Section):
    """Levant's first-order robust exact differentiator (super-twisting)."""

    lipschitz: float = Field(20.0, gt=0, description="rad/s², bound on |d²q/dt²| it can follow")
    lambda0: float = Field(1.1, gt=0, description="gain of the sign term (Levant's 1.1)")
    lambda1: float = Field(1.5, gt=0, description="gain of the square-root term (Levant's 1.5)")


class ObserverConfig(Section):
    """Model-based observer: eq. (6) under the commanded torque predicts, a disturbance state learns the rest.

    Its poles sit at -2 pi bandwidth_hz (a type-3 loop, as the tracking observer's, around the model).
    """

    bandwidth_hz: float = Field(20.0, gt=0, description="the observer's poles, at -2 pi bandwidth_hz")


class EstimationConfig(Section):
    method: EstimatorName = "observer"
    rest_window_s: float = Field(
        0.05, ge=0, le=10.0,
        description="s a count must stay put before the joint reads exactly 0 rad/s; 0: never"
    )
    rest_tolerance_counts: float = Field(
        0.5, gt=0, le=1e6, description="counts of movement still taken as 'put'; 0.5 = the same count"
    )
    max_gap_periods: float = Field(
        20.0, ge=2, le=1e6,
        description="a sample interval longer than this many periods is an error (reset instead)"
    )
    butterworth: ButterworthConfig = ButterworthConfig()
    savgol: SavgolConfig = SavgolConfig()
    tracking: TrackingConfig = TrackingConfig()
    levant: LevantConfig = LevantConfig()
    observer: ObserverConfig = ObserverConfig()
