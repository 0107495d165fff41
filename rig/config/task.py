"""The experiment of Section 7: the straight rule, the reference motion and the disturbance."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from .base import Section


class ConstraintConfig(Section):
    """The rule y = beta x + b, end-effector held at alpha to it.

    beta and b default to the line through the trajectory's end points: the printed -3.57 and 2.02 are
    rounded and leave the paper's own points about 2 mm (in y) off the line.
    """

    beta: float | None = None
    b: float | None = Field(None, description="m")
    alpha_deg: float = Field(
        90.0, gt=0, lt=180, description="link 3 to the rule, degrees (0 and 180: along it)"
    )
    on_line_tolerance: float = Field(1e-4, gt=0, le=0.01, description="m, end point to line, at most")


class TrajectoryConfig(Section):
    start: tuple[float, float] = Field((0.46, 0.38), description="m, end-effector (x, y) at t = 0")
    end: tuple[float, float] = Field((0.53, 0.13), description="m, end-effector (x, y) at t = T")
    duration: float = Field(4.0, gt=0, le=3600.0, description="s, T (at most an hour)")
    elbow: Literal["positive", "negative"] = Field(
        "positive", description="sign of q2 on the constraint; Fig. 12 has q2 > 0"
    )


class DisturbanceConfig(Section):
    """tau_d of Section 7.1: a Gaussian window times a sinusoid per joint, zero before the onset."""

    enabled: bool = True
    amplitudes: tuple[float, ...] = Field((0.1, -0.1, 0.1), description="N·m per joint (signed)")
    frequencies_hz: tuple[Annotated[float, Field(ge=0)], ...] = Field(
        (1.8, 1.35, 0.9), description="sin(3.6 pi t) is 1.8 Hz; below the control rate's Nyquist frequency"
    )
    centre: float = Field(2.0, description="s, t_d")
    width: float = Field(1.0 / 3.0, gt=0, le=3600.0, description="s, mu")
    onset: float = Field(1.0, ge=0, description="s, t_i")

    @model_validator(mode="after")
    def _same_length(self) -> DisturbanceConfig:
        if len(self.amplitudes) != len(self.frequencies_hz):
            raise ValueError(
                f"amplitudes has {len(self.amplitudes)} entries but frequencies_hz {len(self.frequencies_hz)}"
            )
        return self


class TaskConfig(Section):
    # null: the rule is off, free planar motion (rig excite, rig identify); the experiment needs the rule
    constraint: ConstraintConfig | None = ConstraintConfig()
    trajectory: TrajectoryConfig = TrajectoryConfig()
    disturbance: DisturbanceConfig = DisturbanceConfig()
    force_reference: tuple[float, float] = Field((0.0, 0.0), description="lambda_d = [Fx, Mz]_d, N and N·m")
