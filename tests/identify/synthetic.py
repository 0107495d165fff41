"""Records made from the model itself: q of an excitation sampled exactly, τ the true arm's inverse dynamics.

No simulated rig in between: no zero-order hold, no encoder, no controller. What identification must then
recover is known exactly (the true arm's base parameters), so the tests can hold it to rounding.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rig.identify.excitation import Excitation
from rig.identify.recording import Recording
from rig.identify.regressor import BaseSet
from rig.model.dynamics import PlanarArm


def _at_rest(q0_deg, period: float, a, b) -> Excitation:
    """The series with its last coefficients set so each period starts at rest: Σ a_l = 0, Σ l b_l = 0."""
    a, b = np.array(a, dtype=float), np.array(b, dtype=float)
    h = a.shape[1]
    a[:, -1] = -a[:, :-1].sum(axis=1)
    b[:, -1] = -(b[:, :-1] @ np.arange(1, h)) / h
    return Excitation(np.radians(q0_deg), period, a, b)


# 6 s periods of ~16 deg, under 0.75 N·m (the default's torque limit is 1 N·m: a clamped record is refused)
EXCITATION = _at_rest([0.0, 45.0, -45.0], 6.0,
                      0.15 * np.array([[0.6, -0.2, 0.3, 0], [-0.5, 0.9, -0.1, 0], [0.4, 0.2, -0.8, 0]]),
                      0.15 * np.array([[0.5, -0.4, 0.1, 0], [-0.3, 0.3, -0.6, 0], [0.8, -0.1, -0.2, 0]]))


def true_parameters(cfg) -> tuple[PlanarArm, BaseSet, np.ndarray]:
    arm = PlanarArm.from_config(cfg, true_plant=True)
    base = BaseSet.of(PlanarArm.from_config(cfg), cfg.plant.coulomb_velocity)
    return arm, base, base.parameters(arm, cfg.plant.viscous_friction, cfg.plant.coulomb_friction)


def recording(cfg, *, periods: int = 3, noise_std=(0.0, 0.0, 0.0), seed: int = 0,
              exc: Excitation = EXCITATION, trajectory_start: float = 0.0,
              gains=(1.0, 1.0, 1.0)) -> Recording:
    """`periods` periods of exc at cfg's rate; white noise of noise_std (per joint, N·m) on τ; the command
    is the applied torque over each joint's torque-constant gain."""
    dt = cfg.timing.period
    t = np.arange(int(round(periods * exc.period / dt))) * dt
    q, dq, ddq = exc.sample(t)
    _, base, pi = true_parameters(cfg)
    tau = base.torques(pi, q, dq, ddq) / np.asarray(gains)
    tau = tau + np.random.default_rng(seed).normal(size=tau.shape) * np.asarray(noise_std)
    return Recording(Path(f"synthetic-{seed}"), cfg, t, q, tau, q, exc, trajectory_start, periods, {})
