"""The true UARM with the rule taken off (task.constraint null): free planar motion of all three joints.

The same family as ConstrainedPlant (sim_backend.plant): RK4, cfg.plant.substeps steps per control period,
the command held over the period and scaled by the torque-constant error, τd(t) at the stage times, the
same friction law b q̇ + fc tanh(q̇ / v) per joint. What differs is the state: (q, q̇) of every joint,
integrated in the full eq. (1) without the constraint force,

    M(q) q̈ + C(q, q̇) q̇ + G(q) + friction(q̇) = τa + τd,

so λ and the wrench at the sensor are zero (nothing touches the tip). The C simulator core models the rule
only: a free-space SimRig runs this Python plant (sim_backend.compiled.unsupported says so).

Written out in floats for the three joints (rig.model.dynamics' closed form in absolute angles θ = S q:
H(θ) θ̈ = S⁻ᵀ τ − C_θ θ̇ − G_θ, then q̈ = S⁻¹ θ̈), about 4x faster than the matrices; a test holds it to
np.linalg.solve on PlanarArm's M, C and G.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from rig.config import RigConfig
from rig.model.disturbance import Disturbance
from rig.model.dynamics import PlanarArm

from .plant import PlantError, StateForms, Torques, _net_torque

_TIME_TYPES = (int, float, np.floating)


Accel3 = Callable[[float, float, float, float, float, float, float, float, float], tuple[float, float, float]]


def free_accel(arm: PlanarArm, viscous: tuple[float, ...], coulomb: tuple[float, ...],
               coulomb_velocity: float) -> Accel3:
    """(q̈1, q̈2, q̈3) of the free 3-link arm at (q, q̇) under the joint torque u, friction subtracted."""
    if arm.n != 3:
        raise PlantError(f"arm.links: the free plant models 3 links, got {arm.n}")
    w = arm.W.tolist()
    w11, w22, w33 = w[0][0] + arm.inertias[0], w[1][1] + arm.inertias[1], w[2][2] + arm.inertias[2]
    w12, w13, w23 = w[0][1], w[0][2], w[1][2]
    m1, m2, m3 = arm.w.tolist()  # first mass moments per absolute angle (gravity)
    gx, gy = arm.gravity.tolist()
    b1, b2, b3 = viscous
    f1, f2, f3 = coulomb
    iv = 1.0 / coulomb_velocity
    sin, cos, tanh = math.sin, math.cos, math.tanh

    def accel(q1: float, q2: float, q3: float, v1: float, v2: float, v3: float,
              u1: float, u2: float, u3: float) -> tuple[float, float, float]:
        u1 = u1 - b1 * v1 - f1 * tanh(v1 * iv)  # _net_torque per joint
        u2 = u2 - b2 * v2 - f2 * tanh(v2 * iv)
        u3 = u3 - b3 * v3 - f3 * tanh(v3 * iv)
        t1 = q1
        t2 = t1 + q2
        t3 = t2 + q3
        d1 = v1
        d2 = d1 + v2
        d3 = d2 + v3
        c12, c13, c23 = cos(t1 - t2), cos(t1 - t3), cos(t2 - t3)
        s12, s13, s23 = sin(t1 - t2), sin(t1 - t3), sin(t2 - t3)
        h12, h13, h23 = w12 * c12, w13 * c13, w23 * c23
        # right-hand side in θ: S⁻ᵀ u − C_θ θ̇ − G_θ, C_θ θ̇_j = Σ_k W_jk sin(θ_j − θ_k) θ̇_k²
        r1 = u1 - u2 - (w12 * s12 * d2 * d2 + w13 * s13 * d3 * d3)
        r2 = u2 - u3 - (-w12 * s12 * d1 * d1 + w23 * s23 * d3 * d3)
        r3 = u3 - (-w13 * s13 * d1 * d1 - w23 * s23 * d2 * d2)
        if gx != 0.0 or gy != 0.0:
            r1 += m1 * (-gx * sin(t1) + gy * cos(t1))
            r2 += m2 * (-gx * sin(t2) + gy * cos(t2))
            r3 += m3 * (-gx * sin(t3) + gy * cos(t3))
        # H θ̈ = r by Cramer's rule (H symmetric positive definite)
        a11 = w22 * w33 - h23 * h23
        a12 = h13 * h23 - h12 * w33
        a13 = h12 * h23 - h13 * w22
        a22 = w11 * w33 - h13 * h13
        a23 = h12 * h13 - w11 * h23
        a33 = w11 * w22 - h12 * h12
        inv = 1.0 / (w11 * a11 + h12 * a12 + h13 * a13)
        e1 = (a11 * r1 + a12 * r2 + a13 * r3) * inv
        e2 = (a12 * r1 + a22 * r2 + a23 * r3) * inv
        e3 = (a13 * r1 + a23 * r2 + a33 * r3) * inv
        return e1, e2 - e1, e3 - e2

    return accel


class FreePlant(StateForms):
    """The simulated arm in free space; `step(tau, dt)` advances one control period. Deterministic."""

    def __init__(self, cfg: RigConfig, *, disturbance: bool | None = None) -> None:
        self.arm = PlanarArm.from_config(cfg, true_plant=True)
        self.n = self.arm.n
        self.disturbance = Disturbance.from_config(cfg, enabled=disturbance)
        if self.disturbance.n != self.n:
            raise PlantError(f"task.disturbance: {self.disturbance.n} joints, the arm has {self.n}")
        p = cfg.plant
        self.substeps = p.substeps
        self._gain = tuple(1.0 + e for e in p.torque_constant_error)
        self._friction_law = tuple(zip(p.viscous_friction, p.coulomb_friction, strict=True))
        self._inverse_velocity = 1.0 / p.coulomb_velocity
        self._accel = free_accel(self.arm, p.viscous_friction, p.coulomb_friction, p.coulomb_velocity)
        self.reset()

    def reset(self, q: np.ndarray | None = None, dq: np.ndarray | None = None, *, t: float = 0.0) -> None:
        """Start at q (default: every joint at 0), moving at dq (default at rest), at t, no torque."""
        q_new = np.zeros(self.n) if q is None else np.array(q, dtype=float)
        dq_new = np.zeros(self.n) if dq is None else np.array(dq, dtype=float)
        for name, v in (("q", q_new), ("dq", dq_new)):
            if v.shape != (self.n,) or not np.isfinite(v).all():
                raise PlantError(f"plant reset: {name} must be {self.n} finite numbers, got {v.tolist()}")
        self.steps = 0
        self._q, self._dq = tuple(q_new.tolist()), tuple(dq_new.tolist())
        self._tau_a: Torques = (0.0,) * self.n
        self.t = t

    def hold(self, t: float) -> None:
        """The brakes hold every joint where it is: at rest, no torque, the clock at t."""
        self._dq = (0.0,) * self.n
        self._tau_a = (0.0,) * self.n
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
        self._changed()

    def friction_torque(self, dq: np.ndarray) -> np.ndarray:
        """b q̇ + fc tanh(q̇ / v) (n,) N·m, the law of sim_backend.plant per joint."""
        iv = self._inverse_velocity
        law = zip(self._friction_law, np.asarray(dq, dtype=float).tolist(), strict=True)
        return np.array([-_net_torque(0.0, b, fc, iv, w) for (b, fc), w in law])

    def acceleration(self, q: np.ndarray, dq: np.ndarray, u: np.ndarray) -> np.ndarray:
        """q̈ (n,) under the joint torque u = τa + τd: M⁻¹ (u − friction − C q̇ − G)."""
        args = np.concatenate([np.ravel(q), np.ravel(dq), np.ravel(u)]).astype(float).tolist()
        return np.array(self._accel(*args))

    def step(self, tau: np.ndarray, dt: float) -> None:
        """Hold the commanded torque tau (n,) N·m for dt s (RK4, cfg.plant.substeps steps)."""
        a1, a2, a3 = self._tau_a = self._check(tau, dt)
        n = self.substeps
        h = dt / n
        half, sixth = 0.5 * h, h / 6.0
        t0 = self._t
        x1, x2, x3 = self._q
        v1, v2, v3 = self._dq
        f, dist = self._accel, self.disturbance.values
        d0 = dist(t0)
        for k in range(n):
            dh = dist(t0 + (k + 0.5) * h)
            d1 = dist(t0 + (k + 1) * h)
            ua, ub, uc = a1 + d0[0], a2 + d0[1], a3 + d0[2]
            ha, hb, hc = a1 + dh[0], a2 + dh[1], a3 + dh[2]
            k1a, k1b, k1c = f(x1, x2, x3, v1, v2, v3, ua, ub, uc)
            p1, p2, p3 = v1 + half * k1a, v2 + half * k1b, v3 + half * k1c  # k2x
            k2a, k2b, k2c = f(x1 + half * v1, x2 + half * v2, x3 + half * v3, p1, p2, p3, ha, hb, hc)
            r1, r2, r3 = v1 + half * k2a, v2 + half * k2b, v3 + half * k2c  # k3x
            k3a, k3b, k3c = f(x1 + half * p1, x2 + half * p2, x3 + half * p3, r1, r2, r3, ha, hb, hc)
            s1, s2, s3 = v1 + h * k3a, v2 + h * k3b, v3 + h * k3c  # k4x
            k4a, k4b, k4c = f(x1 + h * r1, x2 + h * r2, x3 + h * r3, s1, s2, s3,
                              a1 + d1[0], a2 + d1[1], a3 + d1[2])
            x1 += sixth * (v1 + 2.0 * p1 + 2.0 * r1 + s1)
            x2 += sixth * (v2 + 2.0 * p2 + 2.0 * r2 + s2)
            x3 += sixth * (v3 + 2.0 * p3 + 2.0 * r3 + s3)
            v1 += sixth * (k1a + 2.0 * k2a + 2.0 * k3a + k4a)
            v2 += sixth * (k1b + 2.0 * k2b + 2.0 * k3b + k4b)
            v3 += sixth * (k1c + 2.0 * k2c + 2.0 * k3c + k4c)
            d0 = d1
        if not all(map(math.isfinite, (x1, x2, x3, v1, v2, v3))):
            raise PlantError(f"plant step {self.steps + 1} (t = {t0:.4f} s): the state is not finite")
        self.steps += 1
        y = dt - self._t_carry  # compensated sum, as ConstrainedPlant: t stays the sum of the dt's
        t_new = t0 + y
        self._t_carry = (t_new - t0) - y
        self._t = t_new
        self._q, self._dq = (x1, x2, x3), (v1, v2, v3)
        self._changed()

    def _check(self, tau: np.ndarray, dt: float) -> Torques:
        """The applied torque (1 + err) τ as floats, or a PlantError naming the step and the field."""
        if not (isinstance(dt, _TIME_TYPES) and math.isfinite(dt) and dt > 0.0):
            raise PlantError(f"plant step {self.steps + 1}: dt must be a finite time > 0 s, got {dt!r}")
        shape = np.shape(tau)
        if shape != (self.n,):
            raise PlantError(f"plant step {self.steps + 1}: tau must have shape ({self.n},), got {shape}")
        values = [float(v) for v in (tau.tolist() if isinstance(tau, np.ndarray) else tau)]
        if not all(map(math.isfinite, values)):
            raise PlantError(f"plant step {self.steps + 1}: tau must be {self.n} finite N·m, got {values}")
        return tuple(g * v for g, v in zip(self._gain, values, strict=True))

    def _compute_values(self) -> tuple[float, ...]:
        td = self.disturbance.values(self._t)
        ta = self._tau_a
        ddq = self._accel(*self._q, *self._dq, *(a + d for a, d in zip(ta, td, strict=True)))
        return (*self._q, *self._dq, *ddq, 0.0, 0.0, *(0.0,) * 6, *ta, *td)

    @property
    def torque_gain(self) -> np.ndarray:
        """(1 + torque-constant error) per joint: applied = gain × commanded."""
        return np.array(self._gain)

    def kinetic_energy(self) -> float:
        """½ q̇ᵀM q̇ of the true arm, J (through the matrices, independent of the integrator's closed form)."""
        return self.arm.kinetic_energy(np.array(self._q), np.array(self._dq))

    def energy(self) -> float:
        """Kinetic plus potential energy of the true arm, J (conserved without friction and input)."""
        return self.kinetic_energy() + self.arm.potential_energy(np.array(self._q))
