"""The arm: links (Table 2), gravity, and per-joint hardware (encoder, motor driver, limits)."""

from __future__ import annotations

import math

from pydantic import Field, model_validator

from .base import Section


class LinkConfig(Section):
    """One link of Table 2. `com` is the distance from the link's joint to its centre of mass."""

    mass: float = Field(gt=0, description="kg")
    inertia: float = Field(gt=0, description="kg·m², about the centre of mass, normal to the plane")
    length: float = Field(gt=0, description="m")
    com: float = Field(ge=0, description="m")

    @model_validator(mode="after")
    def _com_on_link(self) -> LinkConfig:
        if self.com > self.length:
            raise ValueError(f"com {self.com} m lies beyond the link's length {self.length} m")
        return self


class EncoderConfig(Section):
    """Quadrature encoder on the motor shaft, read through the gearbox."""

    counts_per_rev: int = Field(gt=0, description="counts per motor revolution, after quadrature (x4)")
    gear_ratio: float = Field(gt=0, description="motor revolutions per joint revolution")
    sign: int = Field(1, description="+1 or -1: direction of counting against the joint angle")
    zero_offset_deg: float = Field(0.0, description="joint angle at count 0, degrees")

    @model_validator(mode="after")
    def _sign(self) -> EncoderConfig:
        if self.sign not in (1, -1):
            raise ValueError(f"sign must be +1 or -1, got {self.sign}")
        return self

    @property
    def counts_per_joint_rev(self) -> float:
        return self.counts_per_rev * self.gear_ratio

    @property
    def zero_offset(self) -> float:
        return math.radians(self.zero_offset_deg)


class MotorConfig(Section):
    """Motor driver, at the joint side of the gearbox."""

    torque_limit: float = Field(gt=0, description="N·m, the driver's own saturation at the joint")
    watchdog_s: float = Field(gt=0, description="s without a valid command before the drive brakes")


class JointConfig(Section):
    name: str
    node_id: int = Field(ge=1, le=31, description="CAN node id of this joint's driver")
    encoder: EncoderConfig
    motor: MotorConfig
    position_limits_deg: tuple[float, float]
    velocity_limit: float = Field(gt=0, description="rad/s")

    @model_validator(mode="after")
    def _limits(self) -> JointConfig:
        lo, hi = self.position_limits_deg
        if not lo < hi:
            raise ValueError(f"position_limits_deg must be [low, high] with low < high, got {[lo, hi]}")
        return self

    @property
    def position_limits(self) -> tuple[float, float]:
        return (math.radians(self.position_limits_deg[0]), math.radians(self.position_limits_deg[1]))


class ArmConfig(Section):
    links: tuple[LinkConfig, ...] = Field(min_length=1)
    gravity: tuple[float, float] = Field(
        (0.0, 0.0), description="m/s², in the arm's plane (x, y); (0, 0) for a horizontal plane"
    )
