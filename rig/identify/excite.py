"""rig excite's run: an excitation designed (or given), run in free space under joint tracking.

The run is an ordinary one (rig.experiment.runner, the supervisor active, samples.bin and the rest); its
folder also gets `excitation.yaml`: the Fourier coefficients, where the first period starts (s after the
first controlled cycle: the approach and the settle) and how many periods were run, which is all
rig identify needs to average the periods.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from rig.config import RigConfig
from rig.control.joint_tracking import JointPlan, JointTracking
from rig.loading import config_from_dict
from rig.model.dynamics import PlanarArm
from rig.yamlfile import read_yaml

from .excitation import Design, Excitation, ExcitationError, Limits, design
from .recording import EXCITATION_FILE
from .regressor import BaseSet


@dataclass(frozen=True)
class Margins:
    """How far inside the rig's limits the excitation stays (the nominal model predicts its torque)."""

    position_deg: float = 10.0  # deg inside each joint's position limits
    velocity: float = 0.7  # of each joint's velocity limit
    acceleration: float = 15.0  # rad/s², no config limit exists for it
    torque: float = 0.5  # of safety.torque_limits: the true arm may need 35 % more, and PD adds some


def free_space(cfg: RigConfig) -> RigConfig:
    """cfg with the rule taken off (task.constraint null) and no injected disturbance, checked as loaded."""
    data = cfg.model_dump(mode="json")
    data["task"]["constraint"] = None
    data["task"]["disturbance"]["enabled"] = False
    return config_from_dict(data, "the free-space config")


def limits_of(cfg: RigConfig, margins: Margins) -> Limits:
    low = np.array([j.position_limits[0] for j in cfg.joints]) + math.radians(margins.position_deg)
    high = np.array([j.position_limits[1] for j in cfg.joints]) - math.radians(margins.position_deg)
    n = cfg.n_joints
    return Limits(low, high, margins.velocity * np.array([j.velocity_limit for j in cfg.joints]),
                  np.full(n, margins.acceleration), margins.torque * np.array(cfg.safety.torque_limits))


def base_set(cfg: RigConfig) -> BaseSet:
    return BaseSet.of(PlanarArm.from_config(cfg), cfg.plant.coulomb_velocity)


def design_for(cfg: RigConfig, pose: np.ndarray, *, period: float, harmonics: int, seed: int,
               margins: Margins = Margins(), **options: Any) -> Design:
    arm = PlanarArm.from_config(cfg)
    return design(arm, base_set(cfg), pose, limits_of(cfg, margins), period=period, harmonics=harmonics,
                  seed=seed, **options)


def read_excitation(path: Path) -> tuple[Excitation, dict[str, Any]]:
    """An excitation.yaml (of a run folder, or one written by rig excite --design-only) and its record."""
    data = read_yaml(path, "excitation", ExcitationError)
    if not isinstance(data, dict) or "excitation" not in data:
        raise ExcitationError(f"{path}: no excitation: section")
    return Excitation.from_dict(data["excitation"], str(path)), data


def write_excitation(path: Path, exc: Excitation, **record: Any) -> None:
    text = yaml.safe_dump({**record, "excitation": exc.to_dict()}, sort_keys=False)
    path.write_text(text, encoding="utf-8")


def plan_for(cfg: RigConfig, exc: Excitation, approach: float, settle: float,
             margins: Margins = Margins()) -> JointPlan:
    def trajectory(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q, dq, ddq = exc.sample(t)
        return q[0], dq[0], ddq[0]

    lim = limits_of(cfg, margins)
    return JointPlan(exc.q0.copy(), trajectory, approach, settle, lim.dq_max, lim.ddq_max)


def run_excitation(cfg: RigConfig, exc: Excitation, *, periods: int, approach: float = 3.0,
                   settle: float = 0.5, backend: str = "sim", out: str | Path = "runs",
                   seed: int | None = None,
                   bandwidth_hz: float = 4.0, progress: Any = None, record: dict[str, Any] | None = None):
    """Run `periods` periods of `exc` (after the approach and the settle) on the free-space version of cfg."""
    from rig.experiment.runner import run_experiment

    if periods < 1:
        raise ExcitationError(f"periods: at least 1, got {periods}")
    free = free_space(cfg)
    plan = plan_for(free, exc, approach, settle)
    duration = plan.trajectory_start + periods * exc.period

    def law(c: RigConfig) -> JointTracking:
        return JointTracking(PlanarArm.from_config(c), plan, bandwidth_hz)

    result = run_experiment(free, backend=backend, out=out, seed=seed, duration=duration, law=law,
                            label="excite", progress=progress)
    write_excitation(result.folder / EXCITATION_FILE, exc, trajectory_start=plan.trajectory_start,
                     periods=periods, approach=approach, settle=settle, bandwidth_hz=bandwidth_hz,
                     **(record or {}))
    return result
