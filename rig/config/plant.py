"""How the simulated plant differs from the nominal model: without a difference adaptation has no work."""

from __future__ import annotations

from pydantic import Field

from .base import Section
from .sim import SimSensorConfig


class PlantConfig(Section):
    mass_factors: tuple[float, ...] = Field((1.10, 1.10, 1.15), description="true mass / nominal, per link")
    inertia_factors: tuple[float, ...] = Field((1.15, 1.15, 1.20), description="true inertia / nominal")
    viscous_friction: tuple[float, ...] = Field((0.010, 0.010, 0.005), description="N·m·s/rad per joint")
    coulomb_friction: tuple[float, ...] = Field((0.004, 0.004, 0.002), description="N·m per joint")
    coulomb_velocity: float = Field(1e-3, gt=0, description="rad/s, tanh smoothing of Coulomb friction")
    torque_constant_error: tuple[float, ...] = Field((0.05, -0.03, 0.04), description="fraction per joint")
    substeps: int = Field(
        1, ge=1, description="RK4 steps per control period; 1 is within 2e-7 rad of 32 (bench/plant.py)"
    )
    sensor: SimSensorConfig = SimSensorConfig()
