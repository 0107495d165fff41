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
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .constraint import MIN_COS_U, LineConstraint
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


Terms = tuple[float, float, float, float, float, float, float]


class ReducedScalar:
    """Eq. (6) on the rule in floats, for the plant's integrator (tests/model tie it to `reduced_terms`).

    `terms(q1)` -> (A_L, h, LᵀG, θ', θ'', cos θ, sin θ) with LᵀC_L q̇1 = h q̇1² and θ = q1 + q2 on σ;
    `multipliers` solves eq. (1) for λ. It repeats LineConstraint.link2_angle's σ without the atan2
    (cos θ, sin θ by rotating u by ψ) and M, C, G's closed form with θ̇3 = 0, as a closure over floats:
    2.3 µs a call here against 117 µs for `reduced_terms` (the plant calls it 4 times a step). The branch
    is the constraint's at construction.
    """

    def __init__(self, arm: PlanarArm, constraint: LineConstraint) -> None:
        if arm.n != 3:
            raise ValueError(f"the rule of Section 7.1 needs a 3-link arm, got {arm.n} links")
        self.arm = arm
        self.constraint = constraint
        self.terms: Callable[[float], Terms] = self._make_terms()
        w = arm.W
        self._w = (float(w[0, 1]), float(w[0, 2]), float(w[1, 2]), float(w[1, 1] + arm.inertias[1]))
        self._cc, self._sc = math.cos(constraint.c), math.sin(constraint.c)
        gx, gy = (float(v) for v in arm.gravity)
        self._g2 = (float(arm.w[1]) * gx, float(arm.w[1]) * gy)  # gravity on θ2's and θ3's mass moments
        self._g3 = float(arm.w[2]) * (-gx * self._sc + gy * self._cc)
        self._gravity = arm.has_gravity
        self._jc3 = -constraint.l3 * (self._cc + constraint.beta * self._sc)  # g_3, constant: θ3 = c

    def _make_terms(self) -> Callable[[float], Terms]:
        cos, sin, sqrt = math.cos, math.sin, math.sqrt
        con, arm = self.constraint, self.arm
        l1, beta = con.l1, con.beta
        k = math.sqrt(1.0 + beta * beta)
        den, bw = con.l2 * k, con._b_wrist
        cpsi, spsi, branch = 1.0 / k, beta / k, float(con.branch)
        h11 = float(arm.W[0, 0] + arm.inertias[0])
        h22 = float(arm.W[1, 1] + arm.inertias[1])
        w12 = float(arm.W[0, 1])
        gravity = arm.has_gravity
        gx, gy = (float(v) for v in arm.gravity)
        m1, m2 = float(arm.w[0]), float(arm.w[1])
        link2_angle = con.link2_angle
        s2_max = 1.0 - MIN_COS_U * MIN_COS_U

        def terms(q1: float) -> Terms:
            c1, s1 = cos(q1), sin(q1)
            s = (l1 * (beta * c1 - s1) + bw) / den  # sin u, u = θ − ψ
            if not s * s < s2_max:
                link2_angle(q1)  # raises the ConstraintError that names q1
            cu = branch * sqrt(1.0 - s * s)
            d1 = -l1 * (beta * s1 + c1) / den / cu
            d2 = (l1 * (s1 - beta * c1) / den + s * d1 * d1) / cu
            ct, st = cpsi * cu - spsi * s, spsi * cu + cpsi * s
            c12 = c1 * ct + s1 * st  # cos(q1 − θ)
            s12 = s1 * ct - c1 * st  # sin(q1 − θ)
            a = h11 + 2.0 * w12 * c12 * d1 + h22 * d1 * d1
            h = -w12 * s12 * (1.0 - d1) * d1 + (w12 * c12 + h22 * d1) * d2
            g = 0.0
            if gravity:
                g = -m1 * (-gx * s1 + gy * c1) - d1 * m2 * (-gx * st + gy * ct)
            return a, h, g, d1, d2, ct, st

        return terms

    def multipliers(
        self, q1: float, terms: Terms, dq1: float, ddq1: float, tau_net: tuple[float, float, float]
    ) -> tuple[float, float]:
        """λ of eq. (1) with f = Jcᵀλ: Jcᵀλ = M q̈ + C q̇ + G − τ_net, from its rows 2 and 3.

        `terms` is terms(q1). In absolute angles θ̇ = (q̇1, θ'q̇1, 0), θ̈ = (q̈1, θ'q̈1 + θ''q̇1², 0);
        row i of Sᵀ(·) sums the θ-rows j ≥ i, and Jc row 1 = Σ_{j≥i} g_j with g_j = −l_j (cos θ_j +
        β sin θ_j). Row 1 is eq. (6) itself, which q̈1 satisfies.
        """
        _, _, _, d1, d2, ct, st = terms
        c1, s1 = math.cos(q1), math.sin(q1)
        cc, sc = self._cc, self._sc
        v1, v2 = dq1, d1 * dq1
        a1, a2 = ddq1, d1 * ddq1 + d2 * dq1 * dq1
        c21, s21 = ct * c1 + st * s1, st * c1 - ct * s1  # cos, sin(θ2 − θ1)
        c31, s31 = cc * c1 + sc * s1, sc * c1 - cc * s1  # (θ3 − θ1)
        c32, s32 = cc * ct + sc * st, sc * ct - cc * st  # (θ3 − θ2)
        w12, w13, w23, h22 = self._w
        r2 = w12 * c21 * a1 + h22 * a2 + w12 * s21 * v1 * v1
        r3 = w13 * c31 * a1 + w23 * c32 * a2 + w13 * s31 * v1 * v1 + w23 * s32 * v2 * v2
        if self._gravity:
            r2 -= -self._g2[0] * st + self._g2[1] * ct
            r3 -= self._g3
        g2 = -self.constraint.l2 * (ct + self.constraint.beta * st)
        g3 = self._jc3
        lam1 = (r2 - tau_net[1] + tau_net[2]) / g2
        return lam1, r3 - tau_net[2] - g3 * lam1
