"""The arm: links (Table 2), gravity, and per-joint hardware (encoder, motor driver, limits)."""

from __future__ import annotations

import math

from pydantic import Field, model_validator

from firmware_protocol.catalogue import CATALOGUE

from .base import Section, one_of

# The drive's torque is what TORQUE_CMD can carry: a larger limit could never be commanded.
TORQUE_WIRE_MAX = min(abs(CATALOGUE.spec("TORQUE_CMD").slot_signals[0].minimum),
                      CATALOGUE.spec("TORQUE_CMD").slot_signals[0].maximum)
_COUNT = CATALOGUE.spec("ENC_STATE").signal("count")
COUNT_HALF_RANGE = 1 << (_COUNT.length - 1)  # the wire's count wraps: one period may move less than this
GRAVITY_MAX = 9.84  # m/s²: Earth's gravity is 9.78-9.83, and the plane takes at most all of it
TURN_DEG = 360.0  # position limits and zero offsets within one turn either way of the count's zero


class LinkConfig(Section):
    """One link of Table 2. `com` is the distance from the link's joint to its centre of mass."""

    # Upper bounds: a tabletop arm's range, a guard against a unit slip (grams, millimetres).
    mass: float = Field(gt=0, le=100.0, description="kg")
    inertia: float = Field(gt=0, le=100.0, description="kg·m², about the centre of mass, normal to the plane")
    length: float = Field(gt=0, le=5.0, description="m")
    com: float = Field(ge=0, le=5.0, description="m")

    @model_validator(mode="after")
    def _com_on_link(self) -> LinkConfig:
        if self.com > self.length:
            raise ValueError(f"com {self.com} m lies beyond the link's length {self.length} m")
        return self


class EncoderConfig(Section):
    """Quadrature encoder on the motor shaft, read through the gearbox."""

    counts_per_rev: int = Field(gt=0, le=1 << 24, description="counts per motor revolution, after x4")
    gear_ratio: float = Field(gt=0, le=10_000.0, description="motor revolutions per joint revolution")
    sign: one_of(1, -1) = Field(1, description="+1 or -1: direction of counting against the joint angle")
    zero_offset_deg: float = Field(0.0, ge=-TURN_DEG, le=TURN_DEG, description="joint angle at count 0, deg")

    @property
    def counts_per_joint_rev(self) -> float:
        return self.counts_per_rev * self.gear_ratio

    @property
    def zero_offset(self) -> float:
        return math.radians(self.zero_offset_deg)


class MotorConfig(Section):
    """Motor driver, at the joint side of the gearbox."""

    torque_limit: float = Field(
        gt=0, le=TORQUE_WIRE_MAX, description="N·m, the driver's own saturation, at most TORQUE_CMD's range"
    )
    watchdog_s: float = Field(gt=0, le=1.0, description="s without a valid command before the drive brakes")


class JointConfig(Section):
    name: str = Field(min_length=1, max_length=32, pattern=r"^[A-Za-z0-9_.-]+$",
                      description="names the joint in every message: letters, digits, _ . -")
    node_id: int = Field(ge=1, le=31, description="CAN node id of this joint's driver")
    encoder: EncoderConfig
    motor: MotorConfig
    position_limits_deg: tuple[float, float] = Field(description="[low, high], within one turn either way")
    velocity_limit: float = Field(gt=0, description="rad/s; at most what the encoder's wire count can follow")

    @model_validator(mode="after")
    def _limits(self) -> JointConfig:
        lo, hi = self.position_limits_deg
        if not lo < hi:
            raise ValueError(f"position_limits_deg must be [low, high] with low < high, got {[lo, hi]}")
        if lo < -TURN_DEG or hi > TURN_DEG:
            raise ValueError(f"position_limits_deg {[lo, hi]} reach beyond one turn (+-{TURN_DEG:g} deg)")
        return self

    @property
    def position_limits(self) -> tuple[float, float]:
        return (math.radians(self.position_limits_deg[0]), math.radians(self.position_limits_deg[1]))


class ArmConfig(Section):
    links: tuple[LinkConfig, ...] = Field(min_length=1)
    gravity: tuple[float, float] = Field(
        (0.0, 0.0), description="m/s², in the arm's plane (x, y); (0, 0) for a horizontal plane"
    )

    @model_validator(mode="after")
    def _earth(self) -> ArmConfig:
        g = math.hypot(*self.gravity)
        if g > GRAVITY_MAX:
            raise ValueError(f"gravity {list(self.gravity)} is {g:.4g} m/s², more than Earth's "
                             f"({GRAVITY_MAX} at most, in the arm's plane)")
        return self

