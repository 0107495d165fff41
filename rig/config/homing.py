"""The lab's first day: where the encoders' zero comes from (rig home), and the return to the start."""

from __future__ import annotations

from pydantic import Field

from .base import Section


class HomingConfig(Section):
    """rig home: the arm held still at a known pose, the offsets that make the counts read it, in a file.

    zero_file null: the joints' encoder.zero_offset_deg are trusted as they are (absolute encoders, or the
    simulated rig's default power-up). Named: every run reads the offsets from it, and refuses to start
    when it is missing or was written at another power-up of the drives (HEARTBEAT.boot).
    """

    zero_file: str | None = Field(None, min_length=1, max_length=4096,
                                  description="path of the zero file rig home writes, relative to the "
                                              "working directory as sensor.calibration (null: none)")
    still_window_s: float = Field(0.3, gt=0, le=10.0, description="s the counts must stay steady")
    still_counts: int = Field(2, ge=0, le=1000, description="counts a still joint may dither by")
    still_timeout_s: float = Field(5.0, gt=0, le=120.0, description="s to wait for stillness, then refuse")
    rule_tolerance_m: float = Field(2.0e-3, gt=0, le=0.05,
                                    description="m: the tip's distance from the rule after zeroing, at most")


class ApproachConfig(Section):
    """The return to the start before the experiment: a quintic in q1 along the rule under NOM."""

    enabled: bool = True
    max_velocity: float = Field(0.5, gt=0, le=5.0, description="rad/s of q1, the quintic's peak")
    max_acceleration: float = Field(2.0, gt=0, le=50.0, description="rad/s² of q1, the quintic's peak")
    settle_position_rad: float = Field(
        5.0e-3, gt=0, le=0.1,
        description="rad of q1 from the start: at it (no approach needed), or settled after one (NOM has no "
                    "integral action: friction leaves ~2 mrad)")
    settle_velocity: float = Field(0.02, gt=0, le=1.0, description="rad/s of q1, settled")
    settle_timeout_s: float = Field(2.0, gt=0, le=30.0, description="s of holding before the approach fails")
