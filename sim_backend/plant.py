"""The true UARM on the rule: the arm of cfg.plant (not the nominal one) held by the rigid constraint φ = 0.

Choices (README, "the simulated plant"):
- Integrated in the one free coordinate q1 of eq. (6) with RK4, cfg.plant.substeps steps per control
  period: q2, q3 = σ(q1) exactly, so |φ| stays at rounding level by construction, and each evaluation is a
  few float operations (rig.model.rule.RuleDynamics) instead of the matrices.
- Torque: the command is held over the period (zero-order hold, like the drives), scaled by the
  torque-constant error: τa = (1 + err) τ. τd(t) (rig.model.disturbance) is evaluated at the stage times.
- Friction per joint, b q̇ + fc tanh(q̇ / v): viscous plus Coulomb smoothed over v = plant.coulomb_velocity.
- λ from the full equation (1): Jcᵀλ = M q̈ + C q̇ + G − (τa + τd − friction) (RuleDynamics.multipliers);
  the wrench at the sensor is rig.model.contact's map of λ.
`state` is computed at its first read after a step (a node reads it once per SYNC).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from rig.config import RigConfig
from rig.model.constraint import ConstraintError, LineConstraint
from rig.model.contact import wrench_components
from rig.model.disturbance import Disturbance
from rig.model.dynamics import PlanarArm
from rig.model.reference import JointReference
from rig.model.rule import RuleDynamics, Terms

from .errors import SimError

Torques = tuple[float, float, float]
TWO_PI = 2.0 * math.pi
_TIME_TYPES = (int, float, np.floating)  # what a dt may be


class PlantError(SimError):
    """The plant was given a bad command or left the constraint's domain; the message says at which step."""


class PlantState(NamedTuple):
    """The true state at time t; ddq, lam and wrench are under the torque held over the last period.

    Immutable, and made as a tuple (a frozen dataclass's __init__ costs more, every SYNC).
    """

    t: float  # s
    q: np.ndarray  # (n,) rad
    dq: np.ndarray  # (n,) rad/s
    ddq: np.ndarray  # (n,) rad/s²
    lam: np.ndarray  # (2,) multipliers of φ (N, N·m): f = Jcᵀλ, eq. (4)
    wrench: np.ndarray  # (6,) [Fx, Fy, Fz, Mx, My, Mz] at the sensor, N and N·m
    tau_applied: np.ndarray  # (n,) N·m, (1 + err) × the held command
    tau_d: np.ndarray  # (n,) N·m, the disturbance at t


def state_layout(n: int) -> tuple[tuple[str, int], ...]:
    """PlantState's arrays in the order of a plant's flat `state_values`, with their lengths (n joints)."""
    return (("q", n), ("dq", n), ("ddq", n), ("lam", 2), ("wrench", 6), ("tau_applied", n), ("tau_d", n))


assert tuple(name for name, _ in state_layout(3)) == PlantState._fields[1:], "state_layout and PlantState"


@functools.cache
def _state_slices(n: int) -> tuple[slice, ...]:
    out, at = [], 0
    for _, width in state_layout(n):
        out.append(slice(at, at + width))
        at += width
    return tuple(out)


def state_slice(n: int, name: str) -> slice:
    """Where PlantState's field `name` lies in a plant's flat `state_values` (n joints)."""
    return _state_slices(n)[PlantState._fields.index(name) - 1]


def state_of(t: float, buf: np.ndarray, n: int) -> PlantState:
    """The PlantState on one read-only float64 buffer laid out as state_layout(n): each field a view of it."""
    return PlantState(t, *[buf[s] for s in _state_slices(n)])


def state_from_values(t: float, values: tuple[float, ...], n: int) -> PlantState:
    """The PlantState of flat state_values: one allocation, the fields read-only views of it."""
    buf = np.array(values)
    buf.setflags(write=False)
    return state_of(t, buf, n)


Accel = Callable[[Terms, float, Torques], tuple[float, float, float, float]]


def _net_torque(u: float, b: float, fc: float, iv: float, w: float) -> float:
    """u − b w − fc tanh(w / v) of one joint (iv = 1/v): the friction law (README, "the simulated plant")."""
    return u - b * w - fc * math.tanh(w * iv)


def _make_accel(viscous: tuple[float, ...], coulomb: tuple[float, ...], coulomb_velocity: float) -> Accel:
    """(q̈1, τ_net1, τ_net2, τ_net3) of eq. (6) at terms(q1), q̇1 under u = τa + τd, τ_net = u − friction.

    A closure over floats, called five times a cycle: the friction law is `_net_torque`'s expression
    written out per joint (the same operations in the same order: the C twin repeats them), and the
    result is one flat tuple (the integrator reads [0]).
    """
    b1, b2, b3 = viscous
    f1, f2, f3 = coulomb
    iv = 1.0 / coulomb_velocity
    tanh = math.tanh

    def accel(terms: Terms, dq1: float, u: Torques) -> tuple[float, float, float, float]:
        a, h, g, d1 = terms[0], terms[1], terms[2], terms[3]
        l2 = d1 - 1.0  # L = (1, l2, −d1), q̇ = L q̇1
        w2, w3 = l2 * dq1, -d1 * dq1
        n1 = u[0] - b1 * dq1 - f1 * tanh(dq1 * iv)  # _net_torque(u1, b1, f1, iv, q̇1)
        n2 = u[1] - b2 * w2 - f2 * tanh(w2 * iv)
        n3 = u[2] - b3 * w3 - f3 * tanh(w3 * iv)
        return (n1 + l2 * n2 - d1 * n3 - h * dq1 * dq1 - g) / a, n1, n2, n3

    return accel


class StateForms:
    """A plant's true state in two forms, each made when first read after a step (None until then):
    `state_values`, its numbers as one flat tuple of floats, for the simulated nodes and the loop (every
    cycle), and `state`, a PlantState of arrays on the same numbers, for everyone else (made only when
    asked for: no numpy object on the cycle). The plant provides `_compute_values()`, `_t`, `n`, and calls
    `_changed()` whenever its state changes."""

    _state: PlantState | None
    _values: tuple[float, ...] | None

    def _changed(self) -> None:
        self._state = None
        self._values = None

    @property
    def state(self) -> PlantState:
        if self._state is None:
            self._state = state_from_values(self._t, self.state_values, self.n)
        return self._state

    @property
    def state_values(self) -> tuple[float, ...]:
        """The state's numbers as one flat tuple of floats laid out as state_layout(n) (no arrays)."""
        if self._values is None:
            self._values = self._compute_values()
        return self._values


class PlantModel:
    """What the true plant is, from the config: the arm of cfg.plant, the rule, where the trajectory starts,
    τd, the friction law, the torque-constant gain, the integrator's substeps. Fixed for the plant's life;
    both implementations of the plant (this module's, the compiled one) are built from it."""

    def __init__(self, cfg: RigConfig, *, disturbance: bool | None = None) -> None:
        self.arm = PlanarArm.from_config(cfg, true_plant=True)
        self.n = self.arm.n
        self.constraint = LineConstraint.from_config(cfg)
        self.reference = JointReference.from_config(cfg, self.constraint)
        self.disturbance = Disturbance.from_config(cfg, enabled=disturbance)
        self.dynamics = RuleDynamics(self.arm, self.constraint)
        p = cfg.plant
        self.substeps = p.substeps
        self.viscous, self.coulomb = tuple(p.viscous_friction), tuple(p.coulomb_friction)
        self.coulomb_velocity = p.coulomb_velocity
        self.inverse_velocity = 1.0 / p.coulomb_velocity  # as the integrator's closure holds it
        self.gain = tuple(1.0 + e for e in p.torque_constant_error)  # applied = gain × commanded

    def start(self, q1: float | None) -> float:
        """q1 to reset to (None: the trajectory's start), checked to lie in the rule's reach."""
        q1 = self.reference.q1_start if q1 is None else float(q1)
        try:
            self.constraint.link2_angle(q1)
        except ConstraintError as exc:
            raise PlantError(f"plant reset: {exc}") from None
        return q1

    def check(self, tau: np.ndarray, dt: float, step: int) -> Torques:
        """The applied torque (1 + err) τ of step `step` as floats, or a PlantError naming the step and the
        field."""
        if not (isinstance(dt, _TIME_TYPES) and math.isfinite(dt) and dt > 0.0):
            raise PlantError(f"plant step {step}: dt must be a finite time > 0 s, got {dt!r}")
        if type(tau) is tuple and len(tau) == 3:  # the drives' held torques (SimRig): no numpy shape
            t0, t1, t2 = tau
            plain = type(t0) is float and type(t1) is float and type(t2) is float
        else:
            plain = False
        if not plain:
            shape = tau.shape if isinstance(tau, np.ndarray) else np.shape(tau)
            if shape != (3,):
                raise PlantError(f"plant step {step}: tau must have shape (3,), got {shape}")
            t0, t1, t2 = tau.tolist() if isinstance(tau, np.ndarray) else tau
        try:
            finite = math.isfinite(t0) and math.isfinite(t1) and math.isfinite(t2)
        except TypeError:
            finite = False
        if not finite:
            raise PlantError(f"plant step {step}: tau must be 3 finite N·m, got {[t0, t1, t2]}")
        g0, g1, g2 = self.gain
        return (g0 * t0, g1 * t1, g2 * t2)

    def c_params(self) -> dict[str, float | int | tuple[float, ...]]:
        """The plant's own constants by the compiled plant's names (csrc/rule_plant.h); the rule's and τd's
        are RuleDynamics.c_params() and Disturbance.c_params(). (ex, ey): the sensor's (Fx, Fy) per unit
        λ1, the contact map of rig.model.contact."""
        ex, ey = wrench_components(1.0, 0.0, self.constraint)[:2]
        return {"viscous": self.viscous, "coulomb": self.coulomb, "inverse_velocity": self.inverse_velocity,
                "gain": self.gain, "substeps": self.substeps, "ex": ex, "ey": ey}


class RulePlant:
    """The simulated arm on the rule, whichever implementation integrates it: its model's parts, and the
    readings that follow from its `state` (which the implementation provides)."""

    state: PlantState

    def __init__(self, model: PlantModel) -> None:
        self.model = model
        self.arm, self.n, self.constraint = model.arm, model.n, model.constraint
        self.reference, self.disturbance, self.substeps = model.reference, model.disturbance, model.substeps

    def friction_torque(self, dq: np.ndarray) -> np.ndarray:
        """b q̇ + fc tanh(q̇ / v) (n,) N·m: the integrator's own expression per joint (feed-forward, tests)."""
        m = self.model
        w = np.asarray(dq, dtype=float).tolist()
        law = zip(m.viscous, m.coulomb, w, strict=True)
        return np.array([-_net_torque(0.0, b, fc, m.inverse_velocity, wk) for b, fc, wk in law])  # bw+fc·t

    @property
    def torque_gain(self) -> np.ndarray:
        """(1 + torque-constant error) per joint: applied = gain × commanded."""
        return np.array(self.model.gain)

    def kinetic_energy(self) -> float:
        """½ q̇ᵀM q̇ of the true arm, J (through the matrices, independent of the integrator's terms)."""
        s = self.state
        return self.arm.kinetic_energy(s.q, s.dq)


class ConstrainedPlant(RulePlant, StateForms):
    """The simulated arm on the rule; `step(tau, dt)` advances one control period. Deterministic."""

    def __init__(self, cfg: RigConfig, *, disturbance: bool | None = None) -> None:
        super().__init__(PlantModel(cfg, disturbance=disturbance))
        model = self.model
        self._reduced = model.dynamics
        self._terms = self._reduced.terms
        self._accel = _make_accel(model.viscous, model.coulomb, model.coulomb_velocity)
        self.reset()

    def reset(self, q1: float | None = None, dq1: float = 0.0, *, t: float = 0.0) -> None:
        """Start at q1 (default: the trajectory's start), moving at dq1 along the rule, at t, no torque."""
        q1 = self.model.start(q1)
        self.steps = 0
        self._q1 = q1
        self._dq1 = float(dq1)
        self._tau_a: Torques = (0.0, 0.0, 0.0)
        self._terms_now: Terms | None = None  # terms(q1) at t, once the state has needed them
        self.t = t

    @property
    def t(self) -> float:
        """The plant's clock, s."""
        return self._t

    @t.setter
    def t(self, value: float) -> None:
        """Set the clock (a braked arm's time goes on): τd and the state follow it."""
        if not math.isfinite(value):
            raise PlantError(f"plant clock must be a finite time in s, got {value!r}")
        self._t = float(value)
        self._t_carry = 0.0
        self._td_now = self.disturbance.values(self._t)  # τd at t
        self._changed()

    def step(self, tau: np.ndarray, dt: float) -> None:
        """Hold the commanded torque tau (n,) N·m for dt s (RK4, cfg.plant.substeps steps)."""
        a0, a1, a2 = self._tau_a = self.model.check(tau, dt, self.steps + 1)
        n = self.substeps
        h = dt / n
        half, sixth = 0.5 * h, h / 6.0  # the products below are (0.5 h) k and (h / 6) Σ, left to right
        t0, x, v = self._t, self._q1, self._dq1
        f, terms, dist = self._accel, self._terms, self.disturbance.values
        td = self._td_now
        u0 = (a0 + td[0], a1 + td[1], a2 + td[2])  # u = τa + τd at the substep's start
        try:  # the step's start too: the last stage's end is first checked here
            tr0 = self._terms_now if self._terms_now is not None else terms(x)
            for k in range(n):
                th = dist(t0 + (k + 0.5) * h)
                td = dist(t0 + (k + 1) * h)
                uh = (a0 + th[0], a1 + th[1], a2 + th[2])
                u1 = (a0 + td[0], a1 + td[1], a2 + td[2])
                k1v = f(tr0, v, u0)[0]
                k2x = v + half * k1v
                k2v = f(terms(x + half * v), k2x, uh)[0]
                k3x = v + half * k2v
                k3v = f(terms(x + half * k2x), k3x, uh)[0]
                k4x = v + h * k3v
                k4v = f(terms(x + h * k3x), k4x, u1)[0]
                x += sixth * (v + 2.0 * k2x + 2.0 * k3x + k4x)
                v += sixth * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
                u0 = u1
                if k + 1 < n:
                    tr0 = terms(x)
        except ConstraintError as exc:
            raise PlantError(f"plant step {self.steps + 1} (t = {t0:.4f} s): {exc}") from None
        self.steps += 1
        y = dt - self._t_carry  # compensated sum: t stays the sum of the dt's to rounding
        t_new = t0 + y
        self._t_carry = (t_new - t0) - y
        self._t = t_new
        self._td_now = td
        self._q1, self._dq1 = x, v
        self._terms_now = None
        self._changed()

    # --- the state: StateForms' two forms, from _compute_values ---------------------------------------

    def _compute_values(self) -> tuple[float, ...]:
        q1, dq1 = self._q1, self._dq1
        td, ta = self._td_now, self._tau_a
        tr = self._terms_now = self._terms(q1)  # the next step's first stage starts here too
        ddq1, n1, n2, n3 = self._accel(tr, dq1, (ta[0] + td[0], ta[1] + td[1], ta[2] + td[2]))
        lam1, lam2 = self._reduced.multipliers(tr, dq1, ddq1, (n1, n2, n3))
        q, dq, ddq = self._reduced.point(tr, q1, dq1, ddq1)
        return (*q, *dq, *ddq, lam1, lam2, *wrench_components(lam1, lam2, self.constraint), *ta, *td)
