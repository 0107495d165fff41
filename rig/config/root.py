"""The whole rig config and the checks that span sections."""

from __future__ import annotations

from pydantic import Field, model_validator

from .arm import ArmConfig, JointConfig
from .base import Section
from .bus import BusConfig, TimingConfig
from .control import ControlConfig
from .estimation import EstimationConfig
from .faults import FaultConfig, check_faults
from .plant import PlantConfig
from .ranges import check_ranges
from .safety import SafetyConfig, check_safety
from .sensor import SensorConfig
from .task import TaskConfig


class RigConfig(Section):
    name: str = Field("UARM", min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$",
                      description="names files (calibrations/<name>-ft<id>): letters, digits, _ . -")
    seed: int = Field(0, ge=0, lt=1 << 64, description="numpy's SeedSequence takes a non-negative int")
    timing: TimingConfig = TimingConfig()
    bus: BusConfig = BusConfig()
    arm: ArmConfig
    joints: tuple[JointConfig, ...] = Field(min_length=1)
    sensor: SensorConfig
    task: TaskConfig = TaskConfig()
    control: ControlConfig = ControlConfig()
    estimation: EstimationConfig = EstimationConfig()
    plant: PlantConfig = PlantConfig()
    safety: SafetyConfig
    faults: tuple[FaultConfig, ...] = ()  # injected into the simulated rig only (sim_backend.faults)

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    @model_validator(mode="after")
    def _consistent(self) -> RigConfig:
        n = len(self.arm.links)
        if len(self.joints) != n:
            raise ValueError(f"joints has {len(self.joints)} entries but arm.links has {n}")
        per_joint = {
            "task.disturbance.amplitudes": self.task.disturbance.amplitudes,
            "task.disturbance.frequencies_hz": self.task.disturbance.frequencies_hz,
            "control.rho": self.control.rho,
            "plant.mass_factors": self.plant.mass_factors,
            "plant.inertia_factors": self.plant.inertia_factors,
            "plant.viscous_friction": self.plant.viscous_friction,
            "plant.coulomb_friction": self.plant.coulomb_friction,
            "plant.torque_constant_error": self.plant.torque_constant_error,
        }
        for key, values in per_joint.items():
            if len(values) != n:
                raise ValueError(f"{key} has {len(values)} entries, expected one per joint ({n})")
        ids = [j.node_id for j in self.joints] + [self.sensor.node_id]
        if len(set(ids)) != len(ids):
            raise ValueError(f"node ids must be distinct, got joints {ids[:-1]} and sensor {ids[-1]}")
        check_ranges(self)
        check_safety(self)
        check_faults(self)
        return self
