"""How the simulated plant differs from the nominal model: without a difference adaptation has no work."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from .base import Section
from .sim import SimSensorConfig

Factor = Annotated[float, Field(gt=0, le=10.0)]  # true / nominal: a plant 10x off is another arm
Friction = Annotated[float, Field(ge=0, le=1.0)]  # N·m·s/rad, N·m: a drive of a few N·m at most
KtError = Annotated[float, Field(gt=-1, lt=1)]  # fraction: -1 would be a motor with no torque at all


class ContactConfig(Section):
    """How the rule holds the tip: rigid (φ = 0 exactly) or a spring and damper on φ (sim_backend.compliant).

    compliant: a force normal to the line, −stiffness·d − damping·ḋ with d the tip's distance from it, and a
    moment about z, −rotational_stiffness·φ2 − rotational_damping·φ̇2 with φ2 link 3's angle off c. The
    rigid contact is its limit as both stiffnesses grow (tests/sim/test_compliant.py).
    """

    kind: Literal["rigid", "compliant"] = "rigid"
    stiffness: float = Field(1.0e5, gt=0, le=1.0e9, description="N/m, normal to the rule")
    damping: float = Field(190.0, ge=0, le=1.0e6,
                           description="N·s/m, normal to the rule (0.3 of critical for 1 kg)")
    rotational_stiffness: float = Field(50.0, gt=0, le=1.0e6, description="N·m/rad, about z")
    rotational_damping: float = Field(1.34, ge=0, le=1.0e4,
                                      description="N·m·s/rad, about z (0.3 of critical)")


class PlantConfig(Section):
    mass_factors: tuple[Factor, ...] = Field((1.10, 1.10, 1.15), description="true mass / nominal, per link")
    inertia_factors: tuple[Factor, ...] = Field((1.15, 1.15, 1.20), description="true inertia / nominal")
    viscous_friction: tuple[Friction, ...] = Field((0.010, 0.010, 0.005), description="N·m·s/rad per joint")
    coulomb_friction: tuple[Friction, ...] = Field((0.004, 0.004, 0.002), description="N·m per joint")
    coulomb_velocity: float = Field(
        1e-3, gt=0, le=10.0, description="rad/s, tanh smoothing of Coulomb friction"
    )
    torque_constant_error: tuple[KtError, ...] = Field((0.05, -0.03, 0.04), description="fraction per joint")
    substeps: int = Field(
        1, ge=1, le=1000,
        description="RK4 steps per control period; 1 is within 2e-7 rad of 32 (bench/plant.py)"
    )
    power_up: Literal["start", "end"] | Annotated[float, Field(ge=-2.0, le=2.0)] | None = Field(
        None, description="where the simulated arm powers up, its encoders counting from zero there: start, "
                          "end, or the tip's distance along the rule from the start toward the end, m; "
                          "null: at the start, with counts as absolute as the config's zero offsets")
    sensor: SimSensorConfig = SimSensorConfig()
    contact: ContactConfig = ContactConfig()
