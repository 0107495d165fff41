"""The excitation: a finite Fourier series per joint (Swevers et al. 1997), periodic, at rest at q0.

    q_i(t) = c_i + Σ_l [a_il / (ω l) sin(ω l t) − b_il / (ω l) cos(ω l t)],   l = 1..H, ω = 2π / T

Every period starts and ends at rest at q0: q̇(0) = Σ_l a_il = 0 and q̈(0) = ω Σ_l l b_il = 0 are two linear
conditions per joint (the coefficients live in their null space), and c_i = q0_i + Σ_l b_il / (ω l) puts
q(0) at q0. `design` picks the coefficients with scipy.optimize (SLSQP) for the smallest condition number of
the base regressor (rig.identify.regressor) stacked over a period, under the joints' position, velocity and
acceleration limits and the drives' torque limit predicted with the nominal model, each with a margin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import minimize

from rig.errors import RigError
from rig.model.dynamics import PlanarArm

from .regressor import BaseSet


class ExcitationError(RigError):
    """No excitation meets the limits, or an excitation file is malformed."""


@dataclass(frozen=True)
class Excitation:
    q0: np.ndarray  # (n,) rad, the rest pose at the start and end of every period
    period: float  # s, T
    a: np.ndarray  # (n, H) rad/s, sine coefficients of q̇
    b: np.ndarray  # (n, H) rad/s, cosine coefficients of q̇

    @property
    def omega(self) -> float:
        return 2.0 * math.pi / self.period

    @property
    def harmonics(self) -> int:
        return self.a.shape[1]

    def sample(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, q̇, q̈), each (N, n), at times t (s from a period's start; any t: the series is periodic)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        w = self.omega * np.arange(1, self.harmonics + 1)  # (H,)
        s, c = np.sin(t[:, None] * w), np.cos(t[:, None] * w)  # (N, H)
        offset = self.q0 + (self.b / w).sum(axis=1)
        q = offset + s @ (self.a / w).T - c @ (self.b / w).T
        dq = c @ self.a.T + s @ self.b.T
        ddq = -s @ (self.a * w).T + c @ (self.b * w).T
        return q, dq, ddq

    def to_dict(self) -> dict[str, Any]:
        return {"q0": self.q0.tolist(), "period": self.period, "a": self.a.tolist(), "b": self.b.tolist()}

    @classmethod
    def from_dict(cls, data: Any, source: str = "excitation") -> Excitation:
        try:
            q0 = np.array(data["q0"], dtype=float)
            a, b = np.array(data["a"], dtype=float), np.array(data["b"], dtype=float)
            period = float(data["period"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ExcitationError(f"{source}: not an excitation (q0, period, a, b): {exc}") from None
        if not (a.ndim == 2 and a.shape == b.shape and a.shape[0] == q0.size and period > 0
                and np.isfinite(a).all() and np.isfinite(b).all() and np.isfinite(q0).all()):
            raise ExcitationError(f"{source}: q0 (n,), a and b (n, H), period > 0 s expected")
        return cls(q0, period, a, b)


@dataclass(frozen=True)
class Limits:
    """What the excitation must stay within (already with their margins)."""

    q_low: np.ndarray  # (n,) rad
    q_high: np.ndarray  # (n,) rad
    dq_max: np.ndarray  # (n,) rad/s
    ddq_max: np.ndarray  # (n,) rad/s²
    tau_max: np.ndarray  # (n,) N·m, nominal model's prediction


def _null_basis(row: np.ndarray) -> np.ndarray:
    """An orthonormal basis (H, H-1) of the vectors orthogonal to `row`."""
    _, _, vt = np.linalg.svd(row[None, :])
    return vt[1:].T


@dataclass
class Design:
    excitation: Excitation
    condition: float  # of the base regressor stacked over one period (the design's samples)
    peak: dict[str, list[float]]  # per joint: |q − q0| max, |q̇| max, |q̈| max, |τ| max (nominal)


class _Problem:
    def __init__(self, arm: PlanarArm, base: BaseSet, q0: np.ndarray, period: float, harmonics: int,
                 limits: Limits, samples: int) -> None:
        self.arm, self.base, self.q0, self.period, self.h = arm, base, q0, period, harmonics
        self.limits = limits
        self.n = q0.size
        self.t = np.linspace(0.0, period, samples, endpoint=False)
        l = np.arange(1, harmonics + 1, dtype=float)
        self.na, self.nb = _null_basis(np.ones(harmonics)), _null_basis(l)
        self.nominal = base.parameters(arm)
        self._last: tuple | None = None

    @property
    def size(self) -> int:
        return 2 * self.n * (self.h - 1)

    def excitation(self, z: np.ndarray) -> Excitation:
        z = z.reshape(self.n, 2, self.h - 1)
        return Excitation(self.q0, self.period, z[:, 0] @ self.na.T, z[:, 1] @ self.nb.T)

    def states(self, z: np.ndarray):
        return self._evaluate(z)[0]

    def _evaluate(self, z: np.ndarray):
        """(q, q̇, q̈), the regressor and the nominal torque at z; the last z's kept (SLSQP asks for the
        objective and the constraints at the same points)."""
        key = z.tobytes()
        if self._last is None or self._last[0] != key:
            states = self.excitation(z).sample(self.t)
            y = self.base.regressor(*states)
            self._last = (key, states, y, y @ self.nominal)
        return self._last[1:]

    def condition(self, z: np.ndarray) -> float:
        return float(np.linalg.cond(self._evaluate(z)[1].reshape(-1, self.base.size)))

    def margins(self, z: np.ndarray) -> np.ndarray:
        """Each limit's least slack over the samples, per joint (≥ 0 feasible), scaled to the limit: 15
        constraints rather than one a sample (SLSQP's subproblem grows with their number)."""
        (q, dq, ddq), _, tau = self._evaluate(z)
        lim = self.limits
        span = lim.q_high - lim.q_low
        return np.concatenate([
            ((lim.q_high - q) / span).min(axis=0), ((q - lim.q_low) / span).min(axis=0),
            (1.0 - np.abs(dq) / lim.dq_max).min(axis=0), (1.0 - np.abs(ddq) / lim.ddq_max).min(axis=0),
            (1.0 - np.abs(tau) / lim.tau_max).min(axis=0),
        ])

    def peak(self, z: np.ndarray) -> dict[str, list[float]]:
        (q, dq, ddq), _, tau = self._evaluate(z)
        return {"q_minus_q0": np.abs(q - self.q0).max(axis=0).tolist(), "dq": np.abs(dq).max(axis=0).tolist(),
                "ddq": np.abs(ddq).max(axis=0).tolist(), "tau_nominal": np.abs(tau).max(axis=0).tolist()}


def design(arm: PlanarArm, base: BaseSet, q0: np.ndarray, limits: Limits, *, period: float = 10.0,
           harmonics: int = 4, seed: int = 0, starts: int = 2, samples: int = 100,
           max_iterations: int = 100) -> Design:
    """The best of `starts` SLSQP runs from random feasible starts; ExcitationError if none is feasible."""
    q0 = np.asarray(q0, dtype=float)
    if harmonics < 2:
        raise ExcitationError(f"harmonics: at least 2 (two conditions per joint hold q0 at rest), "
                              f"got {harmonics}")
    if np.any(q0 <= limits.q_low) or np.any(q0 >= limits.q_high):
        raise ExcitationError(f"pose {np.degrees(q0).round(2).tolist()} deg lies outside the joints' "
                              "position limits (with their margin)")
    prob = _Problem(arm, base, q0, period, harmonics, limits, samples)
    rng = np.random.default_rng(seed)
    best: tuple[float, np.ndarray] | None = None
    for _ in range(starts):
        z = rng.normal(size=prob.size)
        while prob.margins(z).min() < 0.05:  # shrink the random start until it is well inside the limits
            z *= 0.7
        result = minimize(lambda v: math.log(prob.condition(v)), z, method="SLSQP",
                          constraints=[{"type": "ineq", "fun": prob.margins}],
                          options={"maxiter": max_iterations, "ftol": 1e-6})
        zs = result.x
        if prob.margins(zs).min() < 0.0:  # SLSQP may end just outside: take its start's scale back in
            zs = z
        cond = prob.condition(zs)
        if best is None or cond < best[0]:
            best = (cond, zs)
    assert best is not None
    z = _fill(prob, best[1])
    return Design(prob.excitation(z), prob.condition(z), prob.peak(z))


def _fill(prob: _Problem, z: np.ndarray) -> np.ndarray:
    """z scaled up until the first limit binds (bisection on the scale).

    The condition number barely sees the amplitude (the inertial columns grow with it, the Coulomb ones do
    not), but the noise does: the larger the motion, the smaller every standard deviation, the viscous
    friction's above all (it needs speed)."""
    low, high = 1.0, 1.0
    while high < 1e3 and prob.margins(high * z).min() >= 0.0:
        low, high = high, 2.0 * high
    for _ in range(30):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if prob.margins(mid * z).min() >= 0.0 else (low, mid)
    return low * z
