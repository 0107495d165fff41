"""The control law of eq. (14) on the reduced-order errors of eq. (7), with eqs. (10), (11) and (13).

    x1 = q1 − qd1,  x2 = ẋ1 + p x1                                                   eq. (7)
    τ = [F0(xe)] + [ΞΘ] − k0 E x2 − k sgn(L x2) − Jcᵀ λc                              eq. (14)
    λc = λd − kλ ∫(λ − λd) dt                                                         eq. (11)
    Θ̇ = −ρ⁻¹ ΞᵀL x2, projected onto ‖Θ‖ ≤ M_θ                                         eq. (13)

Signs, checked on the reduced error dynamics (n − m = 1, so x2, A_L, LᵀC_L are scalars). With q̇ = L q̇1,
q̈ = L q̈1 + L̇ q̇1, multiplying eq. (1) by Lᵀ removes the constraint force (Jc L = 0 ⇒ Lᵀ Jcᵀ λ = 0), and
substituting q̈1 = ẋ2 + q̈d1 − pẋ1, q̇1 = x2 + q̇d1 − px1 gives
    A_L ẋ2 = −LᵀC_L x2 + Lᵀ(τ − F + τd)             (F the TRUE F(xe) of eq. (8)).
Take V = ½ A_L x2² (+ ½ Θ̃ᵀ R Θ̃ for the adaptive cases). Since Ȧ_L − 2LᵀC_L is skew, i.e. zero for a
scalar, V̇ = x2 Lᵀ(τ − F + τd), and for each term of τ:
- −k0 E x2:      x2 Lᵀ(−k0 E x2) = −k0 x2², because LᵀE = 1 (L's first row is 1, E picks joint 1): stable.
- −k sgn(L x2):  x2 Lᵀ(−k sgn(L x2)) = −k Σ_i |L_i x2| ≤ 0: stable. Eq. (14) prints +k sgn(L x2), which
                 makes this +k Σ|L_i x2| (positive feedback): we use the minus sign (docs/design.md).
- −Jcᵀ λc:       Lᵀ Jcᵀ λc = 0: no effect on the motion; it only sets the contact force, as printed.
- ΞΘ:            with F = F0 + ΞΘ* + ε (Case 1) the residual is x2 LᵀΞΘ̃, cancelled in V̇ by Θ̃ᵀRΘ̇ when
                 RΘ̇ = −ΞᵀL x2: eq. (13) with the sign as printed.
Force loop: from eq. (1) with the rigid constraint, λ = λc + λ_rest (λ_rest from the rest of τ, τd and
the motion), so e = λ − λd obeys ż = e = −kλ z + λ_rest − λd with z = ∫e: stable for kλ > 0, as printed.

Discretisation, explicit Euler over the measured dt: τ at sample k uses Θ_k, and Θ_{k+1} = Θ_k + dt Θ̇_k;
the force integral takes the rectangle that ends at sample k (it includes the new λ), so λc reacts at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from rig.errors import RigError
from rig.floats import floats
from rig.model.constraint import LineConstraint
from rig.model.contact import wrench_to_multipliers
from rig.model.dynamics import PlanarArm
from rig.model.reference import JointReference
from rig.model.rule import RuleDynamics, expand

from .adaptation import AdaptiveLaw
from .approximators import Approximator


class ControlError(RigError):
    """The controller was given input it cannot use (non-finite, wrong shape, non-positive dt)."""


class ControlOutput(NamedTuple):
    """One cycle of the controller; arrays are fresh per cycle (safe to keep).

    Immutable like a frozen dataclass, and made as a tuple: the dataclass's eleven
    object.__setattr__ calls would run every cycle.
    """

    t: float
    tau: np.ndarray  # (n,) N·m, eq. (14)
    qd: np.ndarray  # (n,) rad, reference [qd1; σ(qd1)]
    dqd: np.ndarray  # (n,) rad/s
    x1: float  # rad, eq. (7)
    x2: float  # rad/s, eq. (7)
    lam: np.ndarray  # (2,) measured multipliers λ of φ (f = Jcᵀλ)
    lambda_c: np.ndarray  # (2,) eq. (11)
    theta_norm: float  # ‖Θ‖ (0 for NOM)
    estimate: np.ndarray  # (n,) ΞΘ (zeros for NOM)
    projected: bool  # eq. (13)'s second branch was taken this cycle


# What update_values returns, flat, in this order: (ControlOutput field, how many floats). The loop's form
# of update: the same numbers as plain floats, no arrays. The compiled kernel returns the same order.
VALUES: tuple[tuple[str, int], ...] = (
    ("qd", 3), ("dqd", 3), ("x1", 1), ("x2", 1), ("tau", 3), ("lam", 2), ("lambda_c", 2), ("theta_norm", 1),
)


def output_values(out: ControlOutput) -> tuple[float, ...]:
    """The numbers of `out` that VALUES names, as one flat tuple of floats."""
    flat: list[float] = []
    for name, width in VALUES:
        v = getattr(out, name)
        if width == 1:
            flat.append(float(v))
        else:
            flat += v.tolist()
    return tuple(flat)


@dataclass(frozen=True)
class Gains:
    p: float
    k0: float
    k_vsc: float
    boundary_layer: float
    k_lambda: tuple[float, float]


class Controller:
    """Eq. (14) with an optional estimator ΞΘ; include_nominal selects Case 1 (F0 + ΞΘ) or Case 2 (ΞΘ)."""

    core = "python"  # which implementation this object is (meta.yaml's cores: rig.kernel.ran)

    def __init__(
        self,
        name: str,
        arm: PlanarArm,
        constraint: LineConstraint,
        reference: JointReference,
        gains: Gains,
        force_reference: tuple[float, float],
        approximator: Approximator | None = None,
        adaptive: AdaptiveLaw | None = None,
        include_nominal: bool = True,
    ) -> None:
        if (approximator is None) != (adaptive is None):
            raise ValueError("an approximator needs an adaptive law and the other way round")
        if approximator is None and not include_nominal:
            raise ValueError("without an approximator the law needs the nominal model (NOM)")
        if arm.n != 3:
            raise ValueError(f"the law of Section 7.1 is written for 3 joints, got {arm.n}")
        self.name = name
        self.n = arm.n
        self.gains = gains
        self._p, self._k0, self._k_vsc = float(gains.p), float(gains.k0), float(gains.k_vsc)
        self._layer = float(gains.boundary_layer)
        self._k_lambda = (float(gains.k_lambda[0]), float(gains.k_lambda[1]))
        self.reference = reference
        self.constraint = constraint
        self.approximator = approximator
        self.adaptive = adaptive
        self.include_nominal = include_nominal
        self._dyn = RuleDynamics(arm, constraint)
        self._c = constraint.c
        # λ = P w: wrench_to_multipliers is linear in the wrench; take its matrix once.
        self._P = np.column_stack([wrench_to_multipliers(e, constraint) for e in np.eye(6)])
        self._p_rows = tuple(tuple(float(v) for v in row) for row in self._P)
        lam_d = self._P @ multipliers_wrench(force_reference)
        self.lambda_d = (float(lam_d[0]), float(lam_d[1]))
        self._zeros = np.zeros(self.n)
        self._zeros.flags.writeable = False  # shared by every NOM output
        self._est = np.empty(self.n)  # ΞΘ of update_values, which returns no arrays
        self.reset()

    def c_params(self) -> dict[str, object]:
        """The law's own constants of eqs. (11)-(14), by the names law.c uses (the compiled twin's input)."""
        return {"p": self._p, "k0": self._k0, "k_vsc": self._k_vsc, "boundary_layer": self._layer,
                "k_lambda": self._k_lambda, "p_row1": self._p_rows[0], "p_row2": self._p_rows[1],
                "lambda_d": self.lambda_d, "include_nominal": float(self.include_nominal),
                **self._dyn.c_params()}  # the law's rule is the controller's constraint (one object)

    def reset(self) -> None:
        """Back to t = 0: zero force integral, Θ = 0."""
        self._z1 = 0.0
        self._z2 = 0.0
        if self.adaptive is not None:
            self.adaptive.reset()

    # ------------------------------------------------------------------------------------------
    def check_inputs(self, t: float, q: np.ndarray, dq: np.ndarray, wrench: np.ndarray, dt: float) -> tuple:
        """q, q̇, wrench as float lists, or the one ControlError naming the bad input (the C calls it too)."""
        ql, dql, wl = floats(q), floats(dq), floats(wrench)
        if len(ql) != self.n or len(dql) != self.n or len(wl) != 6:
            raise ControlError(
                f"{self.name}: expected q ({self.n},), dq ({self.n},), wrench (6,), got "
                f"{np.shape(q)}, {np.shape(dq)}, {np.shape(wrench)}"
            )
        if not (math.isfinite(sum(ql) + sum(dql) + sum(wl)) and math.isfinite(t) and math.isfinite(dt)):
            bad = [
                f"{label}={value!r}"
                for label, values in (("q", ql), ("dq", dql), ("wrench", wl), ("t", [t]), ("dt", [dt]))
                for value in values
                if not math.isfinite(value)
            ]
            if not bad:  # each finite, their sum not: values near the end of the float range
                raise ControlError(f"{self.name} at t = {t!r} s: inputs too large to compute with (their sum "
                                   f"is not finite): q={ql!r}, dq={dql!r}, wrench={wl!r}")
            raise ControlError(f"{self.name} at t = {t!r} s: non-finite input {', '.join(bad)}")
        if dt <= 0.0:
            raise ControlError(f"{self.name} at t = {t} s: dt must be > 0 s, got {dt}")
        return ql, dql, wl

    def update(self, t: float, q: np.ndarray, dq: np.ndarray, wrench: np.ndarray, dt: float) -> ControlOutput:
        """One cycle: measured q, q̇ (n,), sensor wrench (6,), dt since the previous sample -> τ."""
        est = np.empty(self.n) if self.adaptive is not None else self._zeros
        ref, x1, x2, tau1, tau2, tau3, lam1, lam2, lc1, lc2, theta_norm, projected = self._cycle(
            t, q, dq, wrench, dt, est)
        return ControlOutput(
            t, np.array((tau1, tau2, tau3)), np.array(ref.q), np.array(ref.dq), x1, x2,
            np.array((lam1, lam2)), np.array((lc1, lc2)), theta_norm, est, projected,
        )

    def update_values(self, t: float, q: np.ndarray, dq: np.ndarray, wrench: np.ndarray,
                      dt: float) -> tuple[float, ...]:
        """update()'s numbers as the flat floats of VALUES (what the cycle records; no arrays made)."""
        ref, x1, x2, tau1, tau2, tau3, lam1, lam2, lc1, lc2, theta_norm, _ = self._cycle(
            t, q, dq, wrench, dt, self._est)
        return (*ref.q, *ref.dq, x1, x2, tau1, tau2, tau3, lam1, lam2, lc1, lc2, theta_norm)

    def _cycle(self, t: float, q: np.ndarray, dq: np.ndarray, wrench: np.ndarray, dt: float,
               est: np.ndarray) -> tuple:
        """The one computation of a cycle, as floats (ΞΘ into `est`); update and update_values package it."""
        ql, dql, wl = self.check_inputs(t, q, dq, wrench, dt)
        p = self._p
        # the reference [qd1; σ(qd1)] as JointReference.__call__ builds it, without q̈d (not needed)
        qd1, dqd1, ddqd1 = self.reference.q1(t)
        th_d, d1_d, _ = self.constraint.link2_angle(qd1)
        ref = expand(qd1, th_d, self._c, d1_d, 0.0, dqd1, 0.0)  # q̈d is not needed: θ'' = 0 stands in
        q1, dq1 = ql[0], dql[0]
        x1 = q1 - qd1
        dx1 = dq1 - dqd1
        x2 = dx1 + p * x1  # eq. (7)

        # eq. (8): F0 on the reduced state, and L = [1, θ' − 1, −θ'] at q1
        terms = self._dyn.terms(q1)
        d1 = terms.d1
        if self.include_nominal:
            f1, f2, f3 = self._dyn.f0(terms, dq1, ddqd1 - p * dx1, dqd1 - p * x1)
        else:
            f1 = f2 = f3 = 0.0
        l2, l3 = d1 - 1.0, -d1

        # eq. (11): λ from the wrench, then the force integral over dt
        a0, a1, a2, a3, a4, a5 = self._p_rows[0]
        b0, b1, b2, b3, b4, b5 = self._p_rows[1]
        w0, w1, w2, w3, w4, w5 = wl
        lam1 = a0 * w0 + a1 * w1 + a2 * w2 + a3 * w3 + a4 * w4 + a5 * w5
        lam2 = b0 * w0 + b1 * w1 + b2 * w2 + b3 * w3 + b4 * w4 + b5 * w5
        lam_d1, lam_d2 = self.lambda_d
        self._z1 += (lam1 - lam_d1) * dt
        self._z2 += (lam2 - lam_d2) * dt
        klam1, klam2 = self._k_lambda
        lc1 = lam_d1 - klam1 * self._z1
        lc2 = lam_d2 - klam2 * self._z2

        # ΞΘ with Θ_k, then eq. (13) advances Θ to the next sample
        if self.adaptive is not None:
            xi = self.approximator.features(q1, dq1, qd1, dqd1, ddqd1)
            self.adaptive.step(xi, (x2, l2 * x2, l3 * x2), dt, out=est)
            projected = self.adaptive.projected
            theta_norm = self.adaptive.norm
            e1, e2, e3 = est.tolist()
        else:
            projected = False
            theta_norm = 0.0
            e1 = e2 = e3 = 0.0

        # eq. (14), term by term: τ = [F0] + [ΞΘ] − k0 E x2 − k sgn(L x2) − Jcᵀλc (the stable VSC sign)
        damping1 = self._k0 * x2  # k0 E x2: E picks joint 1
        k = self._k_vsc
        v1, v2, v3 = _switch((x2, l2 * x2, l3 * x2), self._layer)  # sgn (or sat) of L x2
        vsc1, vsc2, vsc3 = k * v1, k * v2, k * v3
        j1, j2, j3 = self._dyn.jacobian_row1(terms)  # Jc row 2 is [1, 1, 1]
        force1, force2, force3 = j1 * lc1 + lc2, j2 * lc1 + lc2, j3 * lc1 + lc2  # Jcᵀλc
        tau1 = f1 + e1 - damping1 - vsc1 - force1
        tau2 = f2 + e2 - vsc2 - force2
        tau3 = f3 + e3 - vsc3 - force3
        if not math.isfinite(tau1 + tau2 + tau3):
            raise ControlError(
                f"{self.name} at t = {t} s: non-finite torque {[tau1, tau2, tau3]} (x2 = {x2})"
            )
        return ref, x1, x2, tau1, tau2, tau3, lam1, lam2, lc1, lc2, theta_norm, projected


def _switch(s: tuple[float, float, float], layer: float) -> tuple[float, float, float]:
    """sgn(s) per entry (sgn(0) = 0), or sat(s / layer) when the boundary layer is > 0 rad/s."""
    s1, s2, s3 = s
    if layer > 0.0:  # written out per entry: a generator here is a frame per cycle
        return (-1.0 if s1 < -layer else 1.0 if s1 > layer else s1 / layer,
                -1.0 if s2 < -layer else 1.0 if s2 > layer else s2 / layer,
                -1.0 if s3 < -layer else 1.0 if s3 > layer else s3 / layer)
    return (s1 > 0.0) - (s1 < 0.0), (s2 > 0.0) - (s2 < 0.0), (s3 > 0.0) - (s3 < 0.0)


def multipliers_wrench(force_reference: tuple[float, float]) -> np.ndarray:
    """The wrench (6,) of cfg.task.force_reference [Fx, Mz]_d (the other components zero)."""
    w = np.zeros(6)
    w[0], w[5] = force_reference
    return w
