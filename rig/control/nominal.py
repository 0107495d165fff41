"""F0(xe) of eq. (8) and Jc for the rule of Section 7.1, in floats, on the reduced state (q1, q̇1).

The paper writes F(xe) = M(q1)L(q1)(q̈d1 − pẋ1) + C_L(q1, q̇1)(q̇d1 − px1) + G(q1): everything is evaluated
at q = [q1; σ(q1)], q̇ = L q̇1 (xe holds only q1, q̇1 and the reference), so the measured q2, q3 never enter
and Jc L = 0 holds exactly at the point where Jc and L are taken.

`rig.model.reduced.reduced_terms` is the reference implementation (generic numpy, ~90 µs here); this is
the same algebra specialised to the rule, where link 3's absolute angle is the constant c, so that it fits
the 1 ms cycle (tests/control check it against reduced_terms). In absolute angles θ = S q
(rig.model.dynamics), with θ' = dθ2/dq1 and θ'' its derivative:
    S L = [1, θ', 0],   S L̇ = [0, θ'' q̇1, 0],
    M L = Sᵀ (H e1 + θ' H e2),   C_L = M L̇ + C L = Sᵀ (H e2 θ'' q̇1 + C_θ S L),   G = Sᵀ G_θ,
with H_jk = W_jk cos(θj − θk) + δ_jk I_j and C_θ,jk = W_jk sin(θj − θk) θ̇_k of rig.model.dynamics.
"""

from __future__ import annotations

import math

from rig.model.constraint import LineConstraint
from rig.model.dynamics import PlanarArm


class RuleDynamics:
    """The nominal vectors of F(xe) and the Jacobian row of φ1, at q = [q1; σ(q1)]."""

    def __init__(self, arm: PlanarArm, constraint: LineConstraint) -> None:
        if arm.n != 3:
            raise ValueError(f"the rule of Section 7.1 needs a 3-link arm, got {arm.n} links")
        W = arm.W
        self.constraint = constraint
        self._h11 = float(W[0, 0] + arm.inertias[0])
        self._h22 = float(W[1, 1] + arm.inertias[1])
        self._w12, self._w13, self._w23 = float(W[0, 1]), float(W[0, 2]), float(W[1, 2])
        self._c = constraint.c
        self._beta = constraint.beta
        self._l = tuple(float(v) for v in constraint.lengths)
        self._gravity = arm.has_gravity
        self._gx, self._gy = (float(v) for v in arm.gravity)
        self._wm = tuple(float(v) for v in arm.w)

    def link2(self, q1: float) -> tuple[float, float, float]:
        """(θ2, θ', θ'') of the constraint at q1."""
        return self.constraint.link2_angle(q1)

    def F(self, q1: float, dq1: float, a: float, v: float) -> tuple[float, float, float, float, float]:
        """F0 = M L a + C_L v + G at (q1, q̇1), as (F1, F2, F3, θ2, θ'): a = q̈d1 − pẋ1, v = q̇d1 − px1."""
        th2, d1, d2 = self.constraint.link2_angle(q1)
        th3 = self._c
        c12, s12 = math.cos(q1 - th2), math.sin(q1 - th2)
        c13, s13 = math.cos(q1 - th3), math.sin(q1 - th3)
        c23, s23 = math.cos(th2 - th3), math.sin(th2 - th3)
        w12, w13, w23 = self._w12, self._w13, self._w23
        # H e1, H e2 (columns 1 and 2 of H)
        h1 = (self._h11, w12 * c12, w13 * c13)
        h2 = (w12 * c12, self._h22, w23 * c23)
        # C_θ S L q̇1 with θ̇ = [q̇1, θ' q̇1, 0]: row j = Σ_k W_jk sin(θj − θk) θ̇_k (S L)_k
        dd = d1 * d1
        c1 = w12 * s12 * dd * dq1
        c2 = -w12 * s12 * dq1
        c3 = -(w13 * s13 + w23 * s23 * dd) * dq1
        k = d2 * dq1
        f1 = (h1[0] + d1 * h2[0]) * a + (h2[0] * k + c1) * v
        f2 = (h1[1] + d1 * h2[1]) * a + (h2[1] * k + c2) * v
        f3 = (h1[2] + d1 * h2[2]) * a + (h2[2] * k + c3) * v
        if self._gravity:
            gx, gy = self._gx, self._gy
            wm = self._wm
            f1 -= wm[0] * (-gx * math.sin(q1) + gy * math.cos(q1))
            f2 -= wm[1] * (-gx * math.sin(th2) + gy * math.cos(th2))
            f3 -= wm[2] * (-gx * math.sin(th3) + gy * math.cos(th3))
        # Sᵀ: (Sᵀx)_i = Σ_{j≥i} x_j
        return f1 + f2 + f3, f2 + f3, f3, th2, d1

    def jacobian_row1(self, q1: float, th2: float) -> tuple[float, float, float]:
        """∂φ1/∂q at [q1; σ(q1)] (the true sign, as rig.model.constraint.LineConstraint.jacobian)."""
        l1, l2, l3 = self._l
        beta, th3 = self._beta, self._c
        g1 = -l1 * (math.cos(q1) + beta * math.sin(q1))
        g2 = -l2 * (math.cos(th2) + beta * math.sin(th2))
        g3 = -l3 * (math.cos(th3) + beta * math.sin(th3))
        return g1 + g2 + g3, g2 + g3, g3
