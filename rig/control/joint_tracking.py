"""Joint-space tracking for free-space runs (rig excite): computed torque on the nominal model plus PD.

    τ = M̂(q) (q̈r + Kd (q̇r − q̇) + Kp (qr − q)) + Ĉ(q, q̇) q̇ + Ĝ(q)

with M̂, Ĉ, Ĝ of the nominal arm (Table 2, cfg.arm) and Kp = ω², Kd = 2ζω per joint: on the nominal plant
the error obeys ë + 2ζω ė + ω² e = 0; the true plant's difference is what PD absorbs (and what the
identification then measures). The reference is a `JointPlan`: a joint-space quintic from the pose the
first update sees to the plan's start (the approach), at rest there for `settle` s, then the trajectory.
It gives the loop the numbers of rig.control.law.VALUES; the rule's x1, x2, λ and λc do not exist in free
space and are NaN.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rig.model.dynamics import PlanarArm

from .law import VALUES, ControlError, ControlOutput

Trajectory = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]  # t -> (q, q̇, q̈), each (n,)
NAN = float("nan")


def quintic(q_from: np.ndarray, q_to: np.ndarray, duration: float, t: float
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rest-to-rest quintic: s = 10τ³ − 15τ⁴ + 6τ⁵ (zero velocity and acceleration at both ends)."""
    tau = min(max(t / duration, 0.0), 1.0)
    s = tau ** 3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
    ds = 30.0 * tau * tau * (1.0 - tau) ** 2 / duration
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (duration * duration)
    d = q_to - q_from
    return q_from + s * d, ds * d, dds * d


QUINTIC_PEAK_VELOCITY = 1.875  # max ds/dτ of the quintic: its peak velocity is 1.875 Δ / T
QUINTIC_PEAK_ACCELERATION = 10.0 / math.sqrt(3.0)  # max d²s/dτ²: 5.77 Δ / T²


@dataclass
class JointPlan:
    """Approach (quintic from the first pose seen), settle at the start, then `trajectory` from its t = 0."""

    start: np.ndarray  # (n,) rad, where the trajectory begins at rest
    trajectory: Trajectory
    approach: float  # s
    settle: float  # s
    dq_max: np.ndarray  # (n,) rad/s the approach may not exceed
    ddq_max: np.ndarray  # (n,) rad/s²

    @property
    def trajectory_start(self) -> float:
        """s after the first update at which the trajectory's t = 0 falls."""
        return self.approach + self.settle

    def check_approach(self, q_first: np.ndarray) -> None:
        d = np.abs(self.start - q_first)
        v = QUINTIC_PEAK_VELOCITY * d / self.approach
        a = QUINTIC_PEAK_ACCELERATION * d / (self.approach * self.approach)
        if np.any(v > self.dq_max) or np.any(a > self.ddq_max):
            need = max(float(np.max(QUINTIC_PEAK_VELOCITY * d / self.dq_max)),
                       float(np.sqrt(np.max(QUINTIC_PEAK_ACCELERATION * d / self.ddq_max))))
            raise ControlError(
                f"approach: from {np.degrees(q_first).round(1).tolist()} deg to the start "
                f"{np.degrees(self.start).round(1).tolist()} deg in {self.approach:g} s exceeds the joints' "
                f"velocity or acceleration limit; it needs at least {need:.2f} s")

    def reference(self, q_first: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if t < self.approach:
            return quintic(q_first, self.start, self.approach, t)
        if t < self.trajectory_start:
            zero = np.zeros_like(self.start)
            return self.start.copy(), zero, zero.copy()
        return self.trajectory(t - self.trajectory_start)


class JointTracking:
    """The controller; `update(t, q, dq, wrench, dt)` like the five (rig.control.law.Controller)."""

    name = "JOINT"

    def __init__(self, arm: PlanarArm, plan: JointPlan, bandwidth_hz: float = 4.0,
                 damping: float = 1.0) -> None:
        if not (bandwidth_hz > 0 and damping > 0):
            raise ControlError(f"joint tracking: bandwidth {bandwidth_hz} Hz and damping {damping} "
                               "must be > 0")
        self.arm = arm
        self.plan = plan
        w = 2.0 * math.pi * bandwidth_hz
        self.kp, self.kd = w * w, 2.0 * damping * w
        self._t0: float | None = None
        self._q_first: np.ndarray | None = None
        assert [name for name, _ in VALUES] == ["qd", "dqd", "x1", "x2", "tau", "lam", "lambda_c",
                                                "theta_norm"]

    def reset(self) -> None:
        self._t0 = self._q_first = None

    def update(self, t: float, q: np.ndarray, dq: np.ndarray, wrench: np.ndarray, dt: float) -> ControlOutput:
        q = np.asarray(q, dtype=float)
        dq = np.asarray(dq, dtype=float)
        if not (np.isfinite(q).all() and np.isfinite(dq).all()):
            raise ControlError(f"joint tracking: q {q.tolist()} and dq {dq.tolist()} must be finite")
        if self._t0 is None:
            self.plan.check_approach(q)
            self._t0, self._q_first = t, q.copy()
        qr, dqr, ddqr = self.plan.reference(self._q_first, t - self._t0)
        arm = self.arm
        v = ddqr + self.kd * (dqr - dq) + self.kp * (qr - q)
        tau = arm.mass_matrix(q) @ v + arm.coriolis_matrix(q, dq) @ dq + arm.gravity_torque(q)
        nan2 = np.full(2, NAN)
        return ControlOutput(t, tau, qr, dqr, NAN, NAN, nan2, nan2.copy(), 0.0, np.zeros_like(tau), False)

    def update_values(self, t: float, q: np.ndarray, dq: np.ndarray, wrench: np.ndarray,
                      dt: float) -> tuple[float, ...]:
        """update's numbers in VALUES' order (what the loop records)."""
        out = self.update(t, q, dq, wrench, dt)
        return (*out.qd.tolist(), *out.dqd.tolist(), out.x1, out.x2, *out.tau.tolist(), *out.lam.tolist(),
                *out.lambda_c.tolist(), out.theta_norm)
