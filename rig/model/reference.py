"""The reference of Section 7.1: q1d(t) a fifth-degree polynomial over T, and qd = [q1d; σ(q1d)].

q1d goes from the start point's q1 to the end point's q1 (inverse kinematics with link 3 at c and the
configured elbow) with zero velocity and acceleration at both ends, and is held outside [0, T]. The other
joints follow through σ with analytic derivatives: q̇d = L q̇1d, q̈d = L q̈1d + [0; σ''] q̇1d² (rig.model.rule's
`expand`).
"""

from __future__ import annotations

import numpy as np

from rig.config import RigConfig

from .constraint import LineConstraint
from .rule import expand


class JointReference:
    """qd(t), q̇d(t), q̈d(t) (n,) each."""

    def __init__(self, constraint: LineConstraint, q1_start: float, q1_end: float, duration: float) -> None:
        if duration <= 0:
            raise ValueError(f"duration must be > 0 s, got {duration}")
        self.constraint = constraint
        self.q1_start = float(q1_start)
        self.q1_end = float(q1_end)
        self.duration = float(duration)

    @classmethod
    def from_config(cls, cfg: RigConfig, constraint: LineConstraint | None = None) -> JointReference:
        con = constraint if constraint is not None else LineConstraint.from_config(cfg)
        traj = cfg.task.trajectory
        q0 = con.inverse_kinematics(*traj.start, traj.elbow)
        q_end = con.inverse_kinematics(*traj.end, traj.elbow)
        return cls(con, q0[0], q_end[0], traj.duration)

    def q1(self, t: float) -> tuple[float, float, float]:
        """(q1d, q̇1d, q̈1d) at t: 10τ³ − 15τ⁴ + 6τ⁵ with τ = t/T, held outside [0, T]."""
        T = self.duration
        delta = self.q1_end - self.q1_start
        if t <= 0.0:
            return self.q1_start, 0.0, 0.0
        if t >= T:
            return self.q1_end, 0.0, 0.0
        s = t / T
        s2 = s * s
        pos = s2 * s * (10.0 - 15.0 * s + 6.0 * s2)
        vel = s2 * (30.0 - 60.0 * s + 30.0 * s2) / T
        acc = s * (60.0 - 180.0 * s + 120.0 * s2) / (T * T)
        return self.q1_start + delta * pos, delta * vel, delta * acc

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q1, dq1, ddq1 = self.q1(t)
        th, d1, d2 = self.constraint.link2_angle(q1)
        q, dq, ddq = expand(q1, th, self.constraint.c, d1, d2, dq1, ddq1)
        return np.array(q), np.array(dq), np.array(ddq)
