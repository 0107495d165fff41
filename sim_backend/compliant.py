"""The true UARM on a compliant rule: a spring and damper on φ instead of φ = 0 (cfg.plant.contact).

A real rule and a real sensor mount give: the tip may leave the line by a little, and the contact force is
what that spring carries. Integrated on all three coordinates (eq. (1) with f = Jcᵀλ):

    M(q) q̈ + C(q, q̇) q̇ + G(q) = τa + τd − friction(q̇) + Jcᵀλ,
    λ1 = −(k/κ²) φ1 − (c/κ²) φ̇1,   λ2 = −kθ φ2 − cθ φ̇2,     κ = √(1 + β²)

φ1 = βx − y + b is κ times the tip's distance d from the line, and Jc row 1 is ∂φ1/∂q, so the force on the
tip is −k d − c ḋ normal to the line (N/m, N·s/m as configured) and λ2 is the moment about z. As k, kθ grow
the motion and λ tend to the rigid plant's (sim_backend.plant; tests/sim/test_compliant.py).

Same interface and PlantState as ConstrainedPlant, so nodes, runner and logs need nothing new. In absolute
angles θ = S q (rig.model.dynamics) H θ̈ = S⁻ᵀ(τ_net) + g λ1 + e3 λ2 − c(θ, θ̇) − G_θ, g_j = ∂φ1/∂θ_j,
solved in floats; RK4 with enough substeps for the contact's fastest mode (h·(ω + γ) ≤ 0.5). The wrench
is read in the sensor frame at link 3's actual angle (c + φ2).
"""

from __future__ import annotations

import math

import numpy as np

from rig.config import RigConfig
from rig.model.constraint import ConstraintError, LineConstraint
from rig.model.disturbance import Disturbance
from rig.model.dynamics import PlanarArm
from rig.model.reference import JointReference
from rig.model.rule import RuleDynamics

from .plant import _TIME_TYPES, PlantError, StateForms, _net_torque

Vec3 = tuple[float, float, float]
TWO_PI = 2.0 * math.pi
STEP_SCALE = 0.5  # h·(ω + γ) of the contact's fastest mode per RK4 substep, at most


class CompliantPlant(StateForms):
    """The simulated arm on a spring-and-damper rule; `step(tau, dt)` advances one control period."""

    def __init__(self, cfg: RigConfig, *, disturbance: bool | None = None) -> None:
        self.arm = PlanarArm.from_config(cfg, true_plant=True)
        self.n = self.arm.n
        if self.n != 3:
            raise PlantError(f"the compliant rule is written for 3 links, got {self.n}")
        self.constraint = LineConstraint.from_config(cfg)
        self.reference = JointReference.from_config(cfg, self.constraint)
        self.disturbance = Disturbance.from_config(cfg, enabled=disturbance)
        self._rule = RuleDynamics(self.arm, self.constraint)
        p = cfg.plant
        con = self.constraint
        kappa2 = 1.0 + con.beta * con.beta
        contact = p.contact
        self._k1, self._c1 = contact.stiffness / kappa2, contact.damping / kappa2
        self._k2, self._c2 = contact.rotational_stiffness, contact.rotational_damping
        self._gain = tuple(1.0 + e for e in p.torque_constant_error)
        self._friction_law = tuple(zip(p.viscous_friction, p.coulomb_friction, strict=True))
        self._inverse_velocity = 1.0 / p.coulomb_velocity
        w = self.arm.W
        self._w = [[float(w[i, j]) for j in range(3)] for i in range(3)]
        self._inertia = tuple(float(v) for v in self.arm.inertias)
        self._l = (con.l1, con.l2, con.l3)
        self._mw = tuple(float(v) for v in self.arm.w)
        self._gx, self._gy = (float(v) for v in self.arm.gravity)
        self.substeps = max(p.substeps, self._substeps_for(cfg.timing.period))
        self.reset()

    # --- the contact's time scale -----------------------------------------------------------------------
    def _substeps_for(self, dt: float) -> int:
        """RK4 substeps per period so that h·(ω + γ) ≤ STEP_SCALE along the trajectory's span of q1."""
        rate = 0.0
        for q1 in np.linspace(self.reference.q1_start, self.reference.q1_end, 5):
            q = self.constraint.full(float(q1))
            jc = self.constraint.jacobian(q)
            m_inv = np.linalg.inv(self.arm.mass_matrix(q))
            k = jc.T @ np.diag([self._k1, self._k2]) @ jc
            c = jc.T @ np.diag([self._c1, self._c2]) @ jc
            omega = math.sqrt(max(float(np.max(np.linalg.eigvals(m_inv @ k).real)), 0.0))
            gamma = float(np.max(np.linalg.eigvals(m_inv @ c).real))
            rate = max(rate, omega + gamma)
        return max(1, math.ceil(dt * rate / STEP_SCALE))

    # --- state and clock --------------------------------------------------------------------------------
    def reset(self, q1: float | None = None, dq1: float = 0.0, *, t: float = 0.0) -> None:
        """Start on the line (φ = 0, no preload) at q1 (default: the trajectory's start), moving at dq1."""
        q1 = self.reference.q1_start if q1 is None else float(q1)
        try:
            terms = self._rule.terms(q1)
        except ConstraintError as exc:
            raise PlantError(f"plant reset: {exc}") from None
        th2 = math.atan2(terms.sin_t, terms.cos_t)
        self.steps = 0
        self._th = (q1, th2, self.constraint.c)
        self._w_th = (float(dq1), terms.d1 * float(dq1), 0.0)  # θ̇ = S L q̇1: link 3 keeps its angle
        self._tau_a: Vec3 = (0.0, 0.0, 0.0)
        self.t = t

    @property
    def t(self) -> float:
        """The plant's clock, s."""
        return self._t

    @t.setter
    def t(self, value: float) -> None:
        if not math.isfinite(value):
            raise PlantError(f"plant clock must be a finite time in s, got {value!r}")
        self._t = float(value)
        self._t_carry = 0.0
        self._td_now = self.disturbance.values(self._t)
        self._changed()

    # --- eq. (1) with the spring-and-damper λ ----------------------------------------------------------
    def _contact(self, th: Vec3, w: Vec3) -> tuple[float, float, Vec3]:
        """(λ1, λ2, g): the multipliers the spring and damper give at (θ, θ̇), and g = ∂φ1/∂θ."""
        beta, con = self.constraint.beta, self.constraint
        l1, l2, l3 = self._l
        c1, c2, c3 = math.cos(th[0]), math.cos(th[1]), math.cos(th[2])
        s1, s2, s3 = math.sin(th[0]), math.sin(th[1]), math.sin(th[2])
        phi1 = l1 * (beta * c1 - s1) + l2 * (beta * c2 - s2) + l3 * (beta * c3 - s3) + con.b
        g = (-l1 * (c1 + beta * s1), -l2 * (c2 + beta * s2), -l3 * (c3 + beta * s3))
        dphi1 = g[0] * w[0] + g[1] * w[1] + g[2] * w[2]
        phi2 = math.remainder(th[2] - con.c, TWO_PI)
        lam1 = -self._k1 * phi1 - self._c1 * dphi1
        lam2 = -self._k2 * phi2 - self._c2 * w[2]
        return lam1, lam2, g

    def _accel(self, th: Vec3, w: Vec3, u: Vec3) -> tuple[Vec3, float, float]:
        """θ̈ under u = τa + τd (joint torques), with friction and the contact; and λ."""
        lam1, lam2, g = self._contact(th, w)
        iv = self._inverse_velocity
        dq = (w[0], w[1] - w[0], w[2] - w[1])
        n = [_net_torque(u[i], b, fc, iv, dq[i]) for i, (b, fc) in enumerate(self._friction_law)]
        wm, ii = self._w, self._inertia
        d12, d13, d23 = th[0] - th[1], th[0] - th[2], th[1] - th[2]
        h12, h13, h23 = wm[0][1] * math.cos(d12), wm[0][2] * math.cos(d13), wm[1][2] * math.cos(d23)
        k12, k13, k23 = wm[0][1] * math.sin(d12), wm[0][2] * math.sin(d13), wm[1][2] * math.sin(d23)
        h11, h22, h33 = wm[0][0] + ii[0], wm[1][1] + ii[1], wm[2][2] + ii[2]
        w1s, w2s, w3s = w[0] * w[0], w[1] * w[1], w[2] * w[2]
        # Σ_k K_jk θ̇_k², K_jk = W_jk sin(θ_j − θ_k) (rig.model.dynamics's Christoffel form, times θ̇)
        cor = (k12 * w2s + k13 * w3s, -k12 * w1s + k23 * w3s, -k13 * w1s - k23 * w2s)
        gx, gy, mw = self._gx, self._gy, self._mw
        grav = [-mw[j] * (-gx * math.sin(th[j]) + gy * math.cos(th[j])) for j in range(3)]
        # S⁻ᵀ τ in θ: (τ1 − τ2, τ2 − τ3, τ3); the contact enters as g λ1 + e3 λ2
        r1 = n[0] - n[1] + g[0] * lam1 - cor[0] - grav[0]
        r2 = n[1] - n[2] + g[1] * lam1 - cor[1] - grav[1]
        r3 = n[2] + g[2] * lam1 + lam2 - cor[2] - grav[2]
        # H θ̈ = r, H symmetric 3 × 3: Cramer's rule on the cofactors
        a11 = h22 * h33 - h23 * h23
        a12 = h13 * h23 - h12 * h33
        a13 = h12 * h23 - h13 * h22
        a22 = h11 * h33 - h13 * h13
        a23 = h12 * h13 - h11 * h23
        a33 = h11 * h22 - h12 * h12
        det = h11 * a11 + h12 * a12 + h13 * a13
        acc = (
            (a11 * r1 + a12 * r2 + a13 * r3) / det,
            (a12 * r1 + a22 * r2 + a23 * r3) / det,
            (a13 * r1 + a23 * r2 + a33 * r3) / det,
        )
        return acc, lam1, lam2

    # --- stepping -----------------------------------------------------------------------------------------
    def step(self, tau: np.ndarray, dt: float) -> None:
        """Hold the commanded torque tau (n,) N·m for dt s (RK4, self.substeps steps)."""
        ta = self._tau_a = self._check(tau, dt)
        h = dt / self.substeps
        t0 = self._t
        th, w = self._th, self._w_th
        dist = self.disturbance.values
        f = self._accel

        def u_at(td: tuple[float, ...]) -> Vec3:
            return (ta[0] + td[0], ta[1] + td[1], ta[2] + td[2])

        u0 = u_at(self._td_now)
        td = self._td_now
        for k in range(self.substeps):
            uh = u_at(dist(t0 + (k + 0.5) * h))
            td = dist(t0 + (k + 1) * h)
            u1 = u_at(td)
            a1 = f(th, w, u0)[0]
            th2 = _axpy(th, 0.5 * h, w)
            w2 = _axpy(w, 0.5 * h, a1)
            a2 = f(th2, w2, uh)[0]
            th3 = _axpy(th, 0.5 * h, w2)
            w3 = _axpy(w, 0.5 * h, a2)
            a3 = f(th3, w3, uh)[0]
            th4 = _axpy(th, h, w3)
            w4 = _axpy(w, h, a3)
            a4 = f(th4, w4, u1)[0]
            th = tuple(th[i] + h / 6.0 * (w[i] + 2.0 * w2[i] + 2.0 * w3[i] + w4[i]) for i in range(3))
            w = tuple(w[i] + h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]) for i in range(3))
            u0 = u1
        if not all(math.isfinite(v) for v in (*th, *w)):
            raise PlantError(
                f"plant step {self.steps + 1} (t = {t0:.4f} s): the compliant contact diverged "
                f"(plant.contact stiffness too high for {self.substeps} substeps?)"
            )
        self.steps += 1
        y = dt - self._t_carry
        t_new = t0 + y
        self._t_carry = (t_new - t0) - y
        self._t = t_new
        self._td_now = td
        self._th, self._w_th = th, w  # type: ignore[assignment]
        self._changed()

    def _check(self, tau: np.ndarray, dt: float) -> Vec3:
        if not (isinstance(dt, _TIME_TYPES) and math.isfinite(dt) and dt > 0.0):
            raise PlantError(f"plant step {self.steps + 1}: dt must be a finite time > 0 s, got {dt!r}")
        values = list(tau.tolist() if isinstance(tau, np.ndarray) else tau)
        if len(values) != 3:
            raise PlantError(f"plant step {self.steps + 1}: tau must have shape (3,), got {np.shape(tau)}")
        if not all(isinstance(v, int | float) and math.isfinite(v) for v in values):
            raise PlantError(f"plant step {self.steps + 1}: tau must be 3 finite N·m, got {values}")
        g = self._gain
        return (g[0] * values[0], g[1] * values[1], g[2] * values[2])

    # --- the state: StateForms' two forms, from _compute_values ---------------------------------------

    def _compute_values(self) -> tuple[float, ...]:
        th, w = self._th, self._w_th
        td, ta = self._td_now, self._tau_a
        acc, lam1, lam2 = self._accel(th, w, (ta[0] + td[0], ta[1] + td[1], ta[2] + td[2]))
        beta = self.constraint.beta
        c3, s3 = math.cos(th[2]), math.sin(th[2])
        wrench = (lam1 * (beta * c3 - s3), -lam1 * (beta * s3 + c3), 0.0, 0.0, 0.0, lam2)
        return (
            math.remainder(th[0], TWO_PI), math.remainder(th[1] - th[0], TWO_PI),
            math.remainder(th[2] - th[1], TWO_PI),
            w[0], w[1] - w[0], w[2] - w[1],
            acc[0], acc[1] - acc[0], acc[2] - acc[1],
            lam1, lam2, *wrench, *ta, *td,
        )

    def distance(self) -> float:
        """The tip's signed distance from the line now, m (rig.model.constraint's sign)."""
        q = self.state.q
        x, y, _ = self.constraint.end_effector(q)
        return self.constraint.distance(x, y)

    def friction_torque(self, dq: np.ndarray) -> np.ndarray:
        """b q̇ + fc tanh(q̇ / v) (n,) N·m, as the integrator applies it."""
        iv = self._inverse_velocity
        w = np.asarray(dq, dtype=float).tolist()
        law = zip(self._friction_law, w, strict=True)
        return np.array([-_net_torque(0.0, b, fc, iv, wk) for (b, fc), wk in law])

    @property
    def torque_gain(self) -> np.ndarray:
        return np.array(self._gain)

    def kinetic_energy(self) -> float:
        s = self.state
        return self.arm.kinetic_energy(s.q, s.dq)


def _axpy(x: tuple[float, ...], a: float, y: tuple[float, ...]) -> Vec3:
    return (x[0] + a * y[0], x[1] + a * y[1], x[2] + a * y[2])
