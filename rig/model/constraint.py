"""The straight rule of Section 7.1: φ(q) = 0, m = 2, for the 3-link arm, and the reduction q = [q1; σ(q1)].

    φ1 = −y + βx + b                 (the tip on the line y = βx + b)
    φ2 = q1 + q2 + q3 − c,           c = π + atan(β) − α   (link 3 at α to the line)

Jc = ∂φ/∂q is the TRUE Jacobian: the paper prints row 1 with the opposite overall sign (docs/design.md).

σ(q1): with link 3's absolute angle fixed at c, the wrist W = tip − l3 e(c) lies on the parallel line
y = βx + b' (b' = b + β l3 cos c − l3 sin c). With θ = q1 + q2 the absolute angle of link 2 and
ψ = atan(β), u = θ − ψ satisfies  sin u = s(q1) = (β l1 cos q1 − l1 sin q1 + b') / (l2 √(1+β²)).
Two branches, cos u = κ√(1 − s²) with κ = ±1 (link 2 pointing with or against the line's +x
direction); κ is the one through the trajectory's start point solved with the configured elbow sign.
(The elbow sign alone does not name a branch: at the paper's end point both branches have q2 > 0.)
Then θ' = s'/cos u, θ'' = (s'' + s θ'²)/cos u, L = [1, θ' − 1, −θ']ᵀ, L̇ = [0, θ'', −θ'']ᵀ q̇1.
"""

from __future__ import annotations

import math

import numpy as np

from rig.config import RigConfig
from rig.errors import RigError


class ConstraintError(RigError):
    """A configuration off the constraint's domain (beyond reach of the rule, or at its singularity)."""


def wrap_angle(a: float) -> float:
    """a in [−π, π]."""
    return math.remainder(a, 2.0 * math.pi)


def resolve_line(cfg: RigConfig) -> tuple[float, float]:
    """(β, b): as configured, or, when both are null, the line through the trajectory's start and end."""
    con = cfg.task.constraint
    if con.beta is not None and con.b is not None:
        return float(con.beta), float(con.b)
    if (con.beta is None) != (con.b is None):
        raise ConstraintError(
            "task.constraint: give both beta and b, or neither (the line through the end points)"
        )
    (x0, y0), (x1, y1) = cfg.task.trajectory.start, cfg.task.trajectory.end
    if abs(x1 - x0) < 1e-9:
        raise ConstraintError(
            f"task.trajectory: start and end share x = {x0} m; a rule y = beta x + b cannot be vertical"
        )
    beta = (y1 - y0) / (x1 - x0)
    return beta, y0 - beta * x0


def two_link_ik(x: float, y: float, l1: float, l2: float, elbow: int) -> tuple[float, float]:
    """(q1, q2) putting the end of link 2 at (x, y) with sign(q2) = elbow; ConstraintError if out of reach."""
    r2 = x * x + y * y
    cos_q2 = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    if not -1.0 <= cos_q2 <= 1.0:
        raise ConstraintError(
            f"wrist point ({x:.4f}, {y:.4f}) m is {math.sqrt(r2):.4f} m from the base, outside "
            f"[{abs(l1 - l2):.4f}, {l1 + l2:.4f}] m"
        )
    q2 = math.copysign(math.acos(cos_q2), elbow)
    q1 = math.atan2(y, x) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
    return wrap_angle(q1), q2


MIN_COS_U = 1e-3  # |cos u| below this (link 2 within 0.06 deg of the rule) is the end of the reach


class LineConstraint:
    """φ, Jc, J̇c, σ, L, L̇ of Section 7.1 for a 3-link planar arm."""

    m = 2

    def __init__(
        self,
        lengths: tuple[float, float, float],
        beta: float,
        b: float,
        alpha: float,
        branch: int = -1,
    ) -> None:
        if len(lengths) != 3:
            raise ConstraintError(f"the rule of Section 7.1 needs a 3-link arm, got {len(lengths)} links")
        if branch not in (1, -1):
            raise ValueError(f"branch must be +1 or -1, got {branch}")
        self.n = 3
        self.l1, self.l2, self.l3 = (float(v) for v in lengths)
        self.lengths = np.array([self.l1, self.l2, self.l3])
        self.beta = float(beta)
        self.b = float(b)
        self.alpha = float(alpha)
        self.c = math.pi + math.atan(self.beta) - self.alpha
        self.branch = branch
        self._k = math.sqrt(1.0 + self.beta * self.beta)
        self._psi = math.atan(self.beta)
        self._b_wrist = self.b + self.beta * self.l3 * math.cos(self.c) - self.l3 * math.sin(self.c)

    @classmethod
    def rule_of(cls, cfg: RigConfig) -> LineConstraint:
        """The rule of cfg.task with no σ branch chosen yet (from_config chooses it)."""
        beta, b = resolve_line(cfg)
        lengths = tuple(lk.length for lk in cfg.arm.links)
        if len(lengths) != 3:
            raise ConstraintError(f"the rule of Section 7.1 needs a 3-link arm, arm.links has {len(lengths)}")
        return cls(lengths, beta, b, math.radians(cfg.task.constraint.alpha_deg))  # type: ignore[arg-type]

    @classmethod
    def from_config(cls, cfg: RigConfig) -> LineConstraint:
        """The rule of cfg.task; the σ branch is the one through the start point with the configured elbow."""
        con = cls.rule_of(cfg)
        x0, y0 = cfg.task.trajectory.start
        q0 = con.inverse_kinematics(x0, y0, cfg.task.trajectory.elbow)
        con.branch = con.branch_of(q0)
        return con

    def c_params(self) -> dict[str, float]:
        """The rule's constants as compiled code evaluates σ with them (sigma_terms' floats, by name)."""
        return {"l1": self.l1, "l2": self.l2, "l3": self.l3, "beta": self.beta, "b": self.b, "c": self.c,
                "k": self._k, "psi": self._psi, "b_wrist": self._b_wrist, "branch": float(self.branch),
                "min_cos_u": MIN_COS_U}

    # --- kinematics -------------------------------------------------------------------------------
    def end_effector(self, q: np.ndarray) -> tuple[float, float, float]:
        """(x, y, orientation) of the tip of link 3; orientation = q1 + q2 + q3 in [−π, π]."""
        t1 = q[0]
        t2 = t1 + q[1]
        t3 = t2 + q[2]
        x = self.l1 * math.cos(t1) + self.l2 * math.cos(t2) + self.l3 * math.cos(t3)
        y = self.l1 * math.sin(t1) + self.l2 * math.sin(t2) + self.l3 * math.sin(t3)
        return x, y, wrap_angle(t3)

    def tips_xy(self, q: np.ndarray) -> np.ndarray:
        """(N, 2): end_effector's (x, y) for each row of q (N, 3), over whole columns (a run's metrics ask
        for 8000 tips: ~40 ms one call at a time). The same operations in the same order, math's cos and
        sin on the same doubles, so each value has end_effector's bits."""
        q = np.asarray(q, dtype=float)
        t1 = q[:, 0]
        t2 = t1 + q[:, 1]
        t3 = t2 + q[:, 2]
        cos = [np.fromiter(map(math.cos, t.tolist()), float, len(t)) for t in (t1, t2, t3)]
        sin = [np.fromiter(map(math.sin, t.tolist()), float, len(t)) for t in (t1, t2, t3)]
        x = self.l1 * cos[0] + self.l2 * cos[1] + self.l3 * cos[2]
        y = self.l1 * sin[0] + self.l2 * sin[1] + self.l3 * sin[2]
        return np.column_stack([x, y])

    def inverse_kinematics(self, x: float, y: float, elbow: str | int) -> np.ndarray:
        """q (3,): the tip at (x, y), link 3 at orientation c, sign(q2) = elbow ('positive'/'negative')."""
        sign = elbow if isinstance(elbow, int) else (1 if elbow == "positive" else -1)
        wx = x - self.l3 * math.cos(self.c)
        wy = y - self.l3 * math.sin(self.c)
        q1, q2 = two_link_ik(wx, wy, self.l1, self.l2, sign)
        return np.array([q1, q2, wrap_angle(self.c - q1 - q2)])

    def branch_of(self, q: np.ndarray) -> int:
        """κ of the σ branch through q: the sign of cos(θ − ψ), link 2 against the line's direction."""
        cos_u = math.cos(q[0] + q[1] - self._psi)
        if abs(cos_u) < 1e-9:
            raise ConstraintError(f"q = {np.round(q, 6).tolist()} rad: link 2 lies along the rule (singular)")
        return 1 if cos_u > 0.0 else -1

    def distance(self, x: float, y: float) -> float:
        """Signed perpendicular distance of (x, y) from the line, m (positive below it)."""
        return (self.beta * x - y + self.b) / self._k

    # --- φ and its Jacobian -----------------------------------------------------------------------
    def phi(self, q: np.ndarray) -> np.ndarray:
        """φ(q) (2,): [−y + βx + b (m), q1 + q2 + q3 − c (rad, wrapped)]."""
        x, y, _ = self.end_effector(q)
        return np.array([-y + self.beta * x + self.b, wrap_angle(q[0] + q[1] + q[2] - self.c)])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Jc = ∂φ/∂q (2, 3), the true sign (row 1 is minus the printed one)."""
        th = np.cumsum(q)
        g = -self.lengths * (np.cos(th) + self.beta * np.sin(th))  # ∂φ1/∂θ_j
        row1 = np.cumsum(g[::-1])[::-1]  # ∂φ1/∂q_i = Σ_{j≥i} ∂φ1/∂θ_j
        return np.vstack((row1, np.ones(3)))

    def jacobian_dot(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """dJc/dt (2, 3) along q̇."""
        th = np.cumsum(q)
        dth = np.cumsum(dq)
        g_dot = self.lengths * (np.sin(th) - self.beta * np.cos(th)) * dth
        row1 = np.cumsum(g_dot[::-1])[::-1]
        return np.vstack((row1, np.zeros(3)))

    # --- σ and L ------------------------------------------------------------------------------------
    def sigma_terms(self, q1: float) -> tuple[float, float, float, float, float, float]:
        """(cos q1, sin q1, sin u, cos u, θ', θ''): σ at q1 without the atan2 (u = θ − ψ); the one σ that
        link2_angle and the float kernel rig.model.rule build on."""
        c1, s1 = math.cos(q1), math.sin(q1)
        den = self.l2 * self._k
        s = (self.l1 * (self.beta * c1 - s1) + self._b_wrist) / den
        if not s * s < 1.0 - MIN_COS_U * MIN_COS_U:
            raise ConstraintError(
                f"q1 = {q1:.6f} rad is outside the rule's reach: link 2 would have to lie along the rule or"
                f" beyond (sin(theta - psi) = {s:.7f}, singular at +-1)"
            )
        cos_u = self.branch * math.sqrt(1.0 - s * s)
        ds = -self.l1 * (self.beta * s1 + c1) / den
        dds = self.l1 * (s1 - self.beta * c1) / den
        d1 = ds / cos_u
        d2 = (dds + s * d1 * d1) / cos_u
        return c1, s1, s, cos_u, d1, d2

    def link2_angle(self, q1: float) -> tuple[float, float, float]:
        """(θ, θ', θ''): link 2's absolute angle on the constraint and its q1-derivatives (floats)."""
        _, _, s, cos_u, d1, d2 = self.sigma_terms(q1)
        return self._psi + math.atan2(s, cos_u), d1, d2

    def sigma(self, q1: float) -> np.ndarray:
        """σ(q1) = (q2, q3) on the constraint, on the configured branch."""
        th, _, _ = self.link2_angle(q1)
        return np.array([wrap_angle(th - q1), wrap_angle(self.c - th)])

    def full(self, q1: float) -> np.ndarray:
        """[q1, σ(q1)] (3,)."""
        th, _, _ = self.link2_angle(q1)
        return np.array([q1, wrap_angle(th - q1), wrap_angle(self.c - th)])

    def L(self, q: np.ndarray) -> np.ndarray:
        """L = [1; ∂σ/∂q1] (3, 1) at q1 = q[0] (eq. (6))."""
        _, d1, _ = self.link2_angle(float(q[0]))
        return np.array([[1.0], [d1 - 1.0], [-d1]])

    def L_dot(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """dL/dt = [0; ∂²σ/∂q1²] q̇1 (3, 1)."""
        _, _, d2 = self.link2_angle(float(q[0]))
        r = d2 * float(dq[0])
        return np.array([[0.0], [r], [-r]])
