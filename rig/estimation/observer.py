"""Model-based velocity observer: the rig's dynamics predict, the encoder corrects, a disturbance learns.

Per joint the state is (q, q̇, d): angle, velocity and an acceleration the model does not explain (mass and
friction errors, the torque constant, τd). Over an interval dt under the held torque τ the prediction is

    q̈m = model(q, q̇, τ)                          (eq. (6) on the rule: rig.model.rule.RuleDynamics)
    q ← q + q̇ dt + ½ (q̈m + d) dt²,   q̇ ← q̇ + (q̈m + d) dt,   d ← d

and the innovation r = q_measured − q corrects it with the gains of a type-3 loop whose poles all sit at
exp(−2π·bandwidth·dt) (rig.estimation.tracking.tracking_gains, recomputed for a late or missed sample):
q += g_q r, q̇ += g_v r/dt, d += g_a r/dt². Without the model (τ unknown) this is the tracking observer of
order 3; with it, the loop has to follow only the model's error, which is small and slow, so a low
bandwidth (little quantisation noise) still gives no lag when the torque changes fast.

The encoder's quantisation is the measurement noise: one count is Δ, its error uniform with variance Δ²/12.
The bandwidth trades that noise (∝ bandwidth^1.5) against the disturbance's tracking error; the default is
the benchmark's choice (bench/velocity.py; docs/estimation.md).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from rig.model.rule import RuleDynamics

from .base import EstimationError, Estimator
from .tracking import tracking_gains

# q̈ (n,) of the rig under torque tau (n,) at (q, q̇) (n,): the model the observer predicts with
AccelerationModel = Callable[[Sequence[float], Sequence[float], Sequence[float]], Sequence[float]]


class RuleModel:
    """Eq. (6) on the rule as an AccelerationModel: q̈ = L q̈1 + L̇ q̇1 at joint 1's (q1, q̇1).

    The rule holds q2, q3 = σ(q1) exactly, so joint 1's state decides the whole arm's; friction and τd are
    not in it (the observer's disturbance state takes them).
    """

    def __init__(self, dynamics: RuleDynamics) -> None:
        self.dynamics = dynamics

    def __call__(self, q: Sequence[float], dq: Sequence[float], tau: Sequence[float]) -> Sequence[float]:
        return self.dynamics.acceleration(q[0], dq[0], (tau[0], tau[1], tau[2]))[2]


class ModelObserver(Estimator):
    """The observer of the module docstring; `update(q, t, tau)` takes the torque held since the last one."""

    provides_acceleration = True
    uses_torque = True  # the loop passes the torque held since the last sample

    def __init__(
        self, n: int, period: float, bandwidth_hz: float, model: AccelerationModel | None, **kw: Any
    ) -> None:
        super().__init__(n, period, **kw)
        if not bandwidth_hz > 0:
            raise EstimationError(f"observer bandwidth must be > 0 Hz, got {bandwidth_hz}")
        if bandwidth_hz * period >= 0.5:
            raise EstimationError(
                f"observer bandwidth {bandwidth_hz:g} Hz must lie below half the sample rate "
                f"({0.5 / period:g} Hz)"
            )
        self.bandwidth_hz = float(bandwidth_hz)
        self.model = model
        self._nominal_gains = tracking_gains(3, self.bandwidth_hz, self.period)
        self._q = [0.0] * self.n
        self._v = [0.0] * self.n
        self._d = [0.0] * self.n

    def c_params(self) -> dict[str, object]:
        """The constants the compiled twin needs beside the public parameters: the rest test's time
        tolerance and the type-3 loop's gains at the nominal period."""
        return {"window_eps": self._window_eps, "nominal_gains": self._nominal_gains}

    def _reset(self, q: np.ndarray, t: float, dq: np.ndarray) -> None:
        self._q = q.tolist()
        self._v = dq.tolist()
        self._d = [0.0] * self.n

    def _step(self, q: np.ndarray, t: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
        qh, vh, dh = self._q, self._v, self._d
        tau = self._tau
        if tau is None or self.model is None:
            am = [0.0] * self.n
        else:
            am = list(self.model(qh, vh, tau.tolist()))
        on_grid = abs(dt - self.period) <= 1e-9 * self.period
        gq, gv, ga = self._nominal_gains if on_grid else tracking_gains(3, self.bandwidth_hz, dt)
        kv, ka = gv / dt, ga / (dt * dt)
        half = 0.5 * dt * dt
        acc = [0.0] * self.n
        for j, measured in enumerate(q.tolist()):
            a = am[j] + dh[j]
            qp = qh[j] + vh[j] * dt + half * a  # predict
            vp = vh[j] + a * dt
            r = measured - qp  # correct with the innovation
            qh[j] = qp + gq * r
            vh[j] = vp + kv * r
            dh[j] += ka * r
            acc[j] = am[j] + dh[j]
        return np.array(vh), np.array(acc)
