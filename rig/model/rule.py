"""The arm's dynamics on the rule of Section 7.1 in floats: the one kernel the plant and the controller share.

At q = [q1; σ(q1)] link 3's absolute angle is the constant c, so in absolute angles θ = S q
(rig.model.dynamics) θ̇ = (1, θ', 0) q̇1 with θ = θ2 the angle of link 2 and θ', θ'' from
LineConstraint.sigma_terms (the one σ; cos θ, sin θ by rotating u by ψ, no atan2). `terms(q1)` computes,
once per point, σ, the entries of H's columns 1-2 that the reduced scalars need
(H_jk = W_jk cos(θj − θk) + δ_jk I_j, K_jk = W_jk sin(θj − θk) for C_θ,jk = K_jk θ̇_k) and
    A_L = H11 + 2 H12 θ' + H22 θ'²,   LᵀC_L q̇1 = ½ A_L'(q1) q̇1² = h q̇1²,   LᵀG = G_θ1 + θ' G_θ2   eq. (6)
for the plant's integrator. On the same terms:
- `f0`: F0 = M L a + C_L v + G of eq. (8) for the controller, with
  M L = Sᵀ(H e1 + θ' H e2),  C_L = M L̇ + C L = Sᵀ(H e2 θ'' q̇1 + C_θ S L),  G = Sᵀ G_θ;
- `multipliers`: λ of eq. (1), Jcᵀλ = M q̈ + C q̇ + G − τ_net, for the plant's contact force;
- `jacobian_row1`: ∂φ1/∂q = Sᵀ g, g_j = −l_j (cos θ_j + β sin θ_j) (the true sign, docs/design.md);
- `acceleration`: q̈ of eq. (6) under a torque, without friction or τd: the velocity observer's model.
`expand` is the one expansion of a point of the rule into joint space, q = [q1; σ(q1)], q̇ = L q̇1,
q̈ = L q̈1 + L̇ q̇1: the reference, the controller, the plant and the observer all build their joint vectors
with it. `rig.model.reduced.reduced_terms` is the independent generic reference (numpy, much slower);
tests/model and tests/control compare this kernel with it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

from .constraint import LineConstraint
from .dynamics import PlanarArm

TWO_PI = 2.0 * math.pi
Vec3 = tuple[float, float, float]


class Terms(NamedTuple):
    """What terms(q1) returns: the reduced scalars of eq. (6) and the trigonometry they came from."""

    a_l: float  # A_L = LᵀM L, kg·m²
    h: float  # LᵀC_L q̇1 = h q̇1²
    ltg: float  # LᵀG, N·m
    d1: float  # θ' = dθ/dq1 (L = [1, θ' − 1, −θ'])
    d2: float  # θ'' (L̇ = [0, θ'', −θ''] q̇1)
    cos_t: float  # cos θ, θ the absolute angle of link 2
    sin_t: float
    cos1: float  # cos q1
    sin1: float
    h12: float  # H12 = W12 cos(q1 − θ)
    k12: float  # K12 = W12 sin(q1 − θ)


_terms_of = tuple.__new__  # builds a Terms from a tuple without NamedTuple.__new__'s keyword handling


class RulePoint(NamedTuple):
    """A point of the rule in joint space: q = [q1; σ(q1)], q̇ = L q̇1, q̈ = L q̈1 + L̇ q̇1 (floats)."""

    q: Vec3
    dq: Vec3
    ddq: Vec3


_point_of = tuple.__new__  # as _terms_of: a RulePoint without NamedTuple.__new__'s keyword handling


def expand(q1: float, theta: float, c: float, d1: float, d2: float, dq1: float, ddq1: float) -> RulePoint:
    """The one expansion of (q1, q̇1, q̈1) on the rule into the three joints (eq. (6)'s q = [q1; σ(q1)]).

    theta is link 2's absolute angle at q1 (θ = q1 + q2), c link 3's (θ3 = c), d1 = θ', d2 = θ'': so
    q2 = θ − q1, q3 = c − θ (wrapped to [−π, π]), L = [1, θ' − 1, −θ'], L̇ = [0, θ'', −θ''] q̇1.
    """
    l2 = d1 - 1.0
    remainder = math.remainder
    return _point_of(RulePoint, (
        (q1, remainder(theta - q1, TWO_PI), remainder(c - theta, TWO_PI)),
        (dq1, l2 * dq1, -d1 * dq1),
        expand_acceleration(d1, d2, dq1, ddq1),
    ))


def expand_acceleration(d1: float, d2: float, dq1: float, ddq1: float) -> Vec3:
    """`expand`'s q̈ = L q̈1 + L̇ q̇1 alone, for a caller that needs no q, q̇ (the observer's model)."""
    r = d2 * dq1 * dq1
    return ddq1, (d1 - 1.0) * ddq1 + r, -d1 * ddq1 - r


def theta_rates(d1: float, d2: float, dq1: float, ddq1: float) -> tuple[Vec3, Vec3]:
    """The same expansion in absolute angles θ = S q (θ3 = c is fixed): θ̇ = (q̇1, θ' q̇1, 0),
    θ̈ = (q̈1, θ' q̈1 + θ'' q̇1², 0)."""
    return (dq1, d1 * dq1, 0.0), (ddq1, d1 * ddq1 + d2 * dq1 * dq1, 0.0)


class RuleDynamics:
    """Eq. (6), (8) and (1) on the rule in a few float operations, for the plant and the controller.

    `terms` is a closure over floats (a fraction of `reduced_terms`' cost, docs/performance.md; the plant
    calls it 4 times a step, the controller once a cycle). The σ branch is the constraint's.
    """

    def __init__(self, arm: PlanarArm, constraint: LineConstraint) -> None:
        if arm.n != 3:
            raise ValueError(f"the rule of Section 7.1 needs a 3-link arm, got {arm.n} links")
        self.arm = arm
        self.constraint = constraint
        w = arm.W
        self._h11 = float(w[0, 0] + arm.inertias[0])
        self._h22 = float(w[1, 1] + arm.inertias[1])
        self._w12, self._w13, self._w23 = float(w[0, 1]), float(w[0, 2]), float(w[1, 2])
        self._cc, self._sc = math.cos(constraint.c), math.sin(constraint.c)
        self._gravity = arm.has_gravity
        self._gx, self._gy = (float(v) for v in arm.gravity)
        self._m = tuple(float(v) for v in arm.w)  # the links' mass moments of rig.model.dynamics
        self._g3 = -self._m[2] * (-self._gx * self._sc + self._gy * self._cc)  # G_θ3, constant: θ3 = c
        self._beta = constraint.beta
        self._jc3 = -constraint.l3 * (self._cc + constraint.beta * self._sc)  # g_3, constant: θ3 = c
        # the negations of G_θ and g_j done once (−x * y is (−x) * y: the same bits)
        self._nm1, self._nm2, self._ngx = -self._m[0], -self._m[1], -self._gx
        self._nl1, self._nl2 = -constraint.l1, -constraint.l2
        self.terms: Callable[[float], Terms] = self._make_terms()

    def _gravity_theta(self, c1: float, s1: float, ct: float, st: float) -> tuple[float, float, float]:
        """G_θ (3,) in absolute angles: −m_j (−g_x sin θ_j + g_y cos θ_j)."""
        ngx, gy = self._ngx, self._gy
        return self._nm1 * (ngx * s1 + gy * c1), self._nm2 * (ngx * st + gy * ct), self._g3

    def _rotation(self) -> tuple[float, float]:
        """(cos ψ, sin ψ), ψ = atan β: θ = ψ + u is u rotated by ψ (no atan2 in terms)."""
        k = math.sqrt(1.0 + self.constraint.beta * self.constraint.beta)
        return 1.0 / k, self.constraint.beta / k

    def c_params(self) -> dict[str, float | tuple[float, ...]]:
        """Every constant `terms`, `f0`, `multipliers` and the constraint's σ compute with, by name: what a
        compiled twin of this kernel (the host's law and observer, the simulator's plant) is built from.
        `masses_moments` are the links' m_j of G_θ; `gravity` is 1.0 or 0.0."""
        cpsi, spsi = self._rotation()
        return {
            **self.constraint.c_params(), "cpsi": cpsi, "spsi": spsi,
            "h11": self._h11, "h22": self._h22, "w12": self._w12, "w13": self._w13, "w23": self._w23,
            "cc": self._cc, "sc": self._sc, "gravity": float(self._gravity), "gx": self._gx, "gy": self._gy,
            "masses_moments": self._m, "g3": self._g3, "jc3": self._jc3,
        }

    def _make_terms(self) -> Callable[[float], Terms]:
        cpsi, spsi = self._rotation()
        h11, h22, w12 = self._h11, self._h22, self._w12
        gravity = self._gravity
        nm1, nm2, ngx, gy = self._nm1, self._nm2, self._ngx, self._gy  # G_θ1, G_θ2 as _gravity_theta
        sigma = self.constraint.sigma_terms

        def terms(q1: float) -> Terms:
            c1, s1, s, cu, d1, d2 = sigma(q1)
            ct, st = cpsi * cu - spsi * s, spsi * cu + cpsi * s  # θ = ψ + u
            h12 = w12 * (c1 * ct + s1 * st)  # W12 cos(q1 − θ)
            k12 = w12 * (s1 * ct - c1 * st)  # W12 sin(q1 − θ)
            a = h11 + 2.0 * h12 * d1 + h22 * d1 * d1  # eq. (6): A_L, h, LᵀG
            h = -k12 * (1.0 - d1) * d1 + (h12 + h22 * d1) * d2
            g = nm1 * (ngx * s1 + gy * c1) + d1 * (nm2 * (ngx * st + gy * ct)) if gravity else 0.0
            return _terms_of(Terms, (a, h, g, d1, d2, ct, st, c1, s1, h12, k12))

        return terms

    def point(self, terms: Terms, q1: float, dq1: float, ddq1: float) -> RulePoint:
        """`expand` at q1 (terms = terms(q1)), link 2's angle from the kernel's cos θ, sin θ."""
        return expand(q1, math.atan2(terms[6], terms[5]), self.constraint.c, terms[3], terms[4], dq1, ddq1)

    def acceleration(self, q1: float, dq1: float, tau: Vec3) -> tuple[Terms, float, Vec3]:
        """Eq. (6) solved for q̈1 under the joint torques tau, without friction or τd, and its expansion.

        A_L q̈1 = Lᵀτ − h q̇1² − LᵀG: the constraint force does not enter (Lᵀ Jcᵀ = 0). Returns
        (terms(q1), q̈1, the joints' q̈ = L q̈1 + L̇ q̇1 on the rule).
        """
        tr = self.terms(q1)
        a, h, g, d1 = tr[0], tr[1], tr[2], tr[3]
        ddq1 = (tau[0] + (d1 - 1.0) * tau[1] - d1 * tau[2] - h * dq1 * dq1 - g) / a
        return tr, ddq1, expand_acceleration(d1, tr[4], dq1, ddq1)

    def _row3(self, c1: float, s1: float, ct: float, st: float) -> tuple[float, float, float, float]:
        """(H13, K13, H23, K23) with θ3 = c."""
        cc, sc = self._cc, self._sc
        w13, w23 = self._w13, self._w23
        return (
            w13 * (c1 * cc + s1 * sc),
            w13 * (s1 * cc - c1 * sc),
            w23 * (ct * cc + st * sc),
            w23 * (st * cc - ct * sc),
        )

    def f0(self, terms: Terms, dq1: float, a: float, v: float) -> tuple[float, float, float]:
        """F0 = M L a + C_L v + G of eq. (8) at (q1, q̇1) (terms = terms(q1)): a = q̈d1 − pẋ1, v = q̇d1 − px1."""
        _, _, _, d1, d2, ct, st, c1, s1, h12, k12 = terms
        h13, k13, h23, k23 = self._row3(c1, s1, ct, st)
        h22 = self._h22
        # C_θ S L q̇1 with θ̇ = [q̇1, θ' q̇1, 0]: row j = Σ_k K_jk θ̇_k (S L)_k
        dd = d1 * d1
        cor1 = k12 * dd * dq1
        cor2 = -k12 * dq1
        cor3 = -(k13 + k23 * dd) * dq1
        k = d2 * dq1
        f1 = (self._h11 + d1 * h12) * a + (h12 * k + cor1) * v
        f2 = (h12 + d1 * h22) * a + (h22 * k + cor2) * v
        f3 = (h13 + d1 * h23) * a + (h23 * k + cor3) * v
        if self._gravity:
            g1, g2, g3 = self._gravity_theta(c1, s1, ct, st)
            f1 += g1
            f2 += g2
            f3 += g3
        # Sᵀ: (Sᵀx)_i = Σ_{j≥i} x_j
        return f1 + f2 + f3, f2 + f3, f3

    def _jc_theta(self, terms: Terms) -> tuple[float, float, float]:
        """g_j = ∂φ1/∂θ_j = −l_j (cos θ_j + β sin θ_j)."""
        ct, st, c1, s1 = terms[5], terms[6], terms[7], terms[8]
        beta = self._beta
        return self._nl1 * (c1 + beta * s1), self._nl2 * (ct + beta * st), self._jc3

    def jacobian_row1(self, terms: Terms) -> tuple[float, float, float]:
        """∂φ1/∂q at [q1; σ(q1)] (the true sign, as rig.model.constraint.LineConstraint.jacobian)."""
        g1, g2, g3 = self._jc_theta(terms)
        return g1 + g2 + g3, g2 + g3, g3

    def multipliers(
        self, terms: Terms, dq1: float, ddq1: float, tau_net: tuple[float, float, float]
    ) -> tuple[float, float]:
        """λ of eq. (1) with f = Jcᵀλ: Jcᵀλ = M q̈ + C q̇ + G − τ_net, from its rows 2 and 3.

        In absolute angles θ̇ = (q̇1, θ'q̇1, 0), θ̈ = (q̈1, θ'q̈1 + θ''q̇1², 0); row i of Sᵀ(·) sums the
        θ-rows j ≥ i, and Jc row i = Σ_{j≥i} g_j. Row 1 is eq. (6) itself, which q̈1 satisfies.
        """
        _, _, _, d1, d2, ct, st, c1, s1, h12, k12 = terms
        h13, k13, h23, k23 = self._row3(c1, s1, ct, st)
        v1, v2 = dq1, d1 * dq1  # theta_rates, written out: no tuples per call
        a1, a2 = ddq1, d1 * ddq1 + d2 * dq1 * dq1
        r2 = h12 * a1 + self._h22 * a2 - k12 * v1 * v1
        r3 = h13 * a1 + h23 * a2 - k13 * v1 * v1 - k23 * v2 * v2
        if self._gravity:
            r2 += self._nm2 * (self._ngx * st + self._gy * ct)  # G_θ2 (_gravity_theta)
            r3 += self._g3
        g2 = self._nl2 * (ct + self._beta * st)  # g_2 (_jc_theta)
        lam1 = (r2 - tau_net[1] + tau_net[2]) / g2
        return lam1, r3 - tau_net[2] - self._jc3 * lam1
