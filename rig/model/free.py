"""Free planar motion, the rule taken off: q̈ = M(q)⁻¹ (τ − C(q, q̇) q̇ − G(q)) of eq. (1) without Jcᵀλ.

`FreeModel` is that map as the model observer's AccelerationModel (rig.estimation.observer): the nominal
arm, no friction (the observer's disturbance state takes it), as RuleModel is on the rule.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rig.config import RigConfig

from .dynamics import PlanarArm


def free_acceleration(arm: PlanarArm, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """q̈ (n,) of the free arm under the net joint torque tau (n,) N·m."""
    rhs = tau - arm.coriolis_matrix(q, dq) @ dq - arm.gravity_torque(q)
    return np.linalg.solve(arm.mass_matrix(q), rhs)


class FreeModel:
    """The free arm's q̈(q, q̇, τ) as an AccelerationModel (the observer's model in free space)."""

    def __init__(self, arm: PlanarArm) -> None:
        self.arm = arm

    @classmethod
    def from_config(cls, cfg: RigConfig) -> FreeModel:
        """On the NOMINAL arm (Table 2), as the controller's model."""
        return cls(PlanarArm.from_config(cfg))

    def __call__(self, q: Sequence[float], dq: Sequence[float], tau: Sequence[float]) -> Sequence[float]:
        a = free_acceleration(self.arm, np.asarray(q, dtype=float), np.asarray(dq, dtype=float),
                              np.asarray(tau, dtype=float))
        return a.tolist()
