"""The reduced-order model of eq. (6): A_L q̈1 + LᵀC_L q̇1 + LᵀG = Lᵀ(τ + τd), with q = [q1; σ(q1)].

`reduced_terms` builds every matrix of eq. (6)-(8) from M, C, G and L, generically in numpy: the reference
that the float kernel of the rule (rig.model.rule.RuleDynamics, used by the plant and the controller) is
tested against. It is kept independent of that kernel on purpose.
"""

from __future__ import annotations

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
