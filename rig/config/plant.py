"""How the simulated plant differs from the nominal model: without a difference adaptation has no work."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from .base import Section
from .sim import SimSensorConfig

Factor = Annotated[float, Field(gt=0, le=10.0)]  # true / nominal: a plant 10x off is another arm
Friction = Annotated[float, Field(ge=0, le=1.0)]  # N·m·s/rad, N·m: a drive of a few N·m at most
KtError = Annotated[float, Field(gt=-1, lt=1)]  # fraction: -1 would be a motor with no torque at all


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
    sensor: SimSensorConfig = SimSensorConfig()
