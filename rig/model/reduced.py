"""The reduced-order model of eq. (6): A_L q̈1 + LᵀC_L q̇1 + LᵀG = Lᵀ(τ + τd), with q = [q1; σ(q1)].

`reduced_terms` builds every matrix of eq. (6)-(8) from M, C, G and L (what the controller's F(xe) needs).
`ReducedScalar` is the same dynamics for the rule of Section 7.1 in a few float operations, for the plant's
integrator: link 3's absolute angle is the constant c, so in absolute angles θ̇ = (1, θ', 0) q̇1 and
    A_L = H11 + 2 W12 cos(q1 − θ) θ' + H22 θ'²,   LᵀC_L q̇1 = ½ A_L'(q1) q̇1² = h q̇1²,
    LᵀG = G_θ1 + θ' G_θ2.
(tests/model check both against each other and against the generic matrices.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .constraint import LineConstraint
from .dynamics import PlanarArm


@dataclass(frozen=True)
class ReducedTerms:
    """The quantities of eq. (6) at (q, q̇); n-m = 1 so A_L and LᵀC_L are (1, 1)."""

    L: np.ndarray  # (n, 1)
    L_dot: np.ndarray  # (n, 1)
    M: np.ndarray  # (n, n)
    C: np.ndarray  # (n, n)
    G: np.ndarray  # (n,)
    ML: np.ndarray  # (n, 1), M L: multiplies (q̈d1 − p ẋ1) in F(xe) of eq. (8)
    C_L: np.ndarray  # (n, 1), M L̇ + C L: C_L q̇1 is "C_L(q1, q̇1) q̇1" of eq. (6)
    A_L: np.ndarray  # (1, 1), LᵀML
    LtC_L: np.ndarray  # (1, 1), LᵀC_L
    LtG: np.ndarray  # (1,), LᵀG


def reduced_terms(arm: PlanarArm, constraint: LineConstraint, q: np.ndarray, dq: np.ndarray) -> ReducedTerms:
    """A_L, C_L, LᵀG of eq. (6) at (q, q̇) (q need not lie exactly on the constraint: L uses q1)."""
    q = np.asarray(q, dtype=float)
    dq = np.asarray(dq, dtype=float)
    L = constraint.L(q)
    L_dot = constraint.L_dot(q, dq)
    M = arm.mass_matrix(q)
    C = arm.coriolis_matrix(q, dq)
    G = arm.gravity_torque(q)
    ML = M @ L
    C_L = M @ L_dot + C @ L
    return ReducedTerms(L, L_dot, M, C, G, ML, C_L, L.T @ ML, L.T @ C_L, L.T @ G)


class ReducedScalar:
    """Eq. (6) on the rule in floats: `terms(q1)` -> (A_L, h, LᵀG, θ', θ'') with LᵀC_L q̇1 = h q̇1²."""

    def __init__(self, arm: PlanarArm, constraint: LineConstraint) -> None:
        if arm.n != 3:
            raise ValueError(f"the rule of Section 7.1 needs a 3-link arm, got {arm.n} links")
        self.constraint = constraint
        self._h11 = float(arm.W[0, 0] + arm.inertias[0])
        self._h22 = float(arm.W[1, 1] + arm.inertias[1])
        self._w12 = float(arm.W[0, 1])
        gx, gy = (float(v) for v in arm.gravity)
        self._gravity = arm.has_gravity
        self._gx, self._gy = gx, gy
        self._m1, self._m2 = float(arm.w[0]), float(arm.w[1])

    def terms(self, q1: float) -> tuple[float, float, float, float, float]:
        th, d1, d2 = self.constraint.link2_angle(q1)
        c12 = math.cos(q1 - th)
        s12 = math.sin(q1 - th)
        w12 = self._w12
        a = self._h11 + 2.0 * w12 * c12 * d1 + self._h22 * d1 * d1
        h = -w12 * s12 * (1.0 - d1) * d1 + (w12 * c12 + self._h22 * d1) * d2
        g = 0.0
        if self._gravity:
            gx, gy = self._gx, self._gy
            g1 = -self._m1 * (-gx * math.sin(q1) + gy * math.cos(q1))
            g2 = -self._m2 * (-gx * math.sin(th) + gy * math.cos(th))
            g = g1 + d1 * g2
        return a, h, g, d1, d2
