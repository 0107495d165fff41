"""Closed-loop runs of the controllers against the simulated plant's TRUE q, q̇ and wrench (no bus, 1 kHz).

Runs are shared between tests (session scope): each 4 s run costs well under a second.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from rig.config import RigConfig
from rig.control import make_controller
from rig.loading import load_config
from sim_backend.plant import ConstrainedPlant

NAMES = ("nom", "nn1", "nn2", "fs1", "fs2")


@dataclass(frozen=True)
class Run:
    name: str
    t: np.ndarray  # (N,)
    x1: np.ndarray  # (N,) rad
    x2: np.ndarray  # (N,) rad/s
    tau: np.ndarray  # (N, n) N·m commanded
    lam: np.ndarray  # (N, 2) measured multipliers
    wrench: np.ndarray  # (N, 6)
    tau_d: np.ndarray  # (N, n)
    L: np.ndarray  # (N, n) L(q1) at each sample
    theta_norm: np.ndarray  # (N,)
    projected: np.ndarray  # (N,) bool

    def window(self, t0: float, t1: float) -> np.ndarray:
        return (self.t >= t0) & (self.t <= t1)


def simulate(cfg: RigConfig, name: str, *, disturbance: bool, duration: float = 4.0) -> Run:
    plant = ConstrainedPlant(cfg, disturbance=disturbance)
    ctrl = make_controller(cfg, name)
    con = ctrl.constraint
    dt = cfg.timing.period
    steps = int(round(duration / dt))
    rows = []
    for k in range(steps + 1):
        s = plant.state
        out = ctrl.update(s.t, s.q, s.dq, s.wrench, dt)
        d1 = con.link2_angle(float(s.q[0]))[1]
        rows.append((s.t, out.x1, out.x2, out.tau, out.lam, s.wrench, s.tau_d, (1.0, d1 - 1.0, -d1),
                     out.theta_norm, out.projected))
        if k < steps:
            plant.step(out.tau, dt)
    cols = list(zip(*rows, strict=True))
    return Run(name, *(np.array(c) for c in cols))


def exact_plant(cfg: RigConfig) -> RigConfig:
    """cfg with the simulated plant = the nominal model: factors 1, no friction, exact torque constant."""
    n = cfg.n_joints
    plant = cfg.plant.model_copy(update={
        "mass_factors": (1.0,) * n, "inertia_factors": (1.0,) * n, "viscous_friction": (0.0,) * n,
        "coulomb_friction": (0.0,) * n, "torque_constant_error": (0.0,) * n,
    })
    return cfg.model_copy(update={"plant": plant})


@pytest.fixture(scope="session")
def run_closed_loop():
    """simulate(cfg, name, disturbance=..., duration=4.0) -> Run, for tests that need their own config."""
    return simulate


@pytest.fixture(scope="session")
def exact_model_cfg(cfg) -> RigConfig:
    return exact_plant(cfg)


@pytest.fixture(scope="session")
def cfg() -> RigConfig:
    return load_config()


@pytest.fixture(scope="session")
def disturbed_runs(cfg) -> dict[str, Run]:
    """The experiment of Section 7: default plant (model error), the disturbance, Table 3's gains."""
    return {name: simulate(cfg, name, disturbance=True) for name in NAMES}


@pytest.fixture(scope="session")
def model_error_runs(cfg) -> dict[str, Run]:
    """The default plant's departure from the nominal model, no disturbance."""
    return {name: simulate(cfg, name, disturbance=False) for name in ("nom", "nn1", "fs1")}
