"""The planar arm's dynamics linear in its base parameters, plus friction: τ = Y(q, q̇, q̈) π.

In absolute angles θ = S q the arm's generalised forces are F = H(θ) θ̈ + C_θ θ̇ + G_θ with
H_jk = W_jk cos(θ_j − θ_k) + δ_jk I_j and W_jk = Σ_i m_i a_ij a_ik (rig.model.dynamics). For j < k,
W_jk = l_j w_k with w_k = Σ_{i ≥ k} m_i a_ik, the first mass moment carried by joint k's absolute angle.
So every inertial term is one of (docs/identification.md):

    ZZ_j = I_j + Σ_i m_i a_ij²   (j = 1..n)   the inertia about joint j of link j and the masses beyond it
    MX_k = w_k                   (k = 2..n)   link k's first moment plus the masses beyond it at l_k
    MX_1 = w_1                   (gravity only) which a horizontal plane never excites

and τ = Sᵀ F. Friction adds, per joint, b_i q̇_i (viscous) and fc_i tanh(q̇_i / v) (Coulomb, smoothed as the
simulated plant smooths it). The masses, centres of mass and inertias one by one are not in τ: only these
combinations are (rig.identify.physical picks a consistent arm that reproduces them).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rig.model.dynamics import PlanarArm


@dataclass(frozen=True)
class BaseSet:
    """The regressor's columns for an arm of known lengths: names, units and how to evaluate them."""

    lengths: np.ndarray  # (n,) m
    gravity: np.ndarray  # (2,) m/s² in the plane
    coulomb_velocity: float  # rad/s, the tanh smoothing of Coulomb friction

    @property
    def n(self) -> int:
        return self.lengths.size

    @property
    def has_gravity(self) -> bool:
        return bool(np.any(self.gravity != 0.0))

    @property
    def inertial_names(self) -> tuple[str, ...]:
        n = self.n
        first = (1,) if self.has_gravity else ()
        return (*(f"ZZ{j}" for j in range(1, n + 1)), *(f"MX{k}" for k in (*first, *range(2, n + 1))))

    @property
    def names(self) -> tuple[str, ...]:
        n = self.n
        joints = range(1, n + 1)
        return (*self.inertial_names, *(f"FV{i}" for i in joints), *(f"FC{i}" for i in joints))

    @property
    def units(self) -> tuple[str, ...]:
        return tuple({"Z": "kg·m²", "M": "kg·m", "V": "N·m·s/rad", "C": "N·m"}[
            name[1] if name[0] == "F" else name[0]] for name in self.names)

    @property
    def n_inertial(self) -> int:
        return len(self.inertial_names)

    @property
    def size(self) -> int:
        return self.n_inertial + 2 * self.n

    @classmethod
    def of(cls, arm: PlanarArm, coulomb_velocity: float) -> BaseSet:
        return cls(arm.lengths.copy(), arm.gravity.copy(), float(coulomb_velocity))

    def regressor(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """Y (N, n, p) at N states (q, q̇, q̈ each (N, n)): τ_k = Y[k] @ π."""
        q, dq, ddq = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (q, dq, ddq))
        n, big_n = self.n, q.shape[0]
        th, dth, ddth = np.cumsum(q, axis=1), np.cumsum(dq, axis=1), np.cumsum(ddq, axis=1)
        diff = th[:, :, None] - th[:, None, :]  # θ_j − θ_k
        cos, sin = np.cos(diff), np.sin(diff)
        # term[:, j, k] = cos(θ_j − θ_k) θ̈_k + sin(θ_j − θ_k) θ̇_k²: what W_jk multiplies in F_j
        term = cos * ddth[:, None, :] + sin * (dth * dth)[:, None, :]
        f = np.zeros((big_n, n, self.n_inertial))  # generalised forces in θ, per inertial column
        f[:, np.arange(n), np.arange(n)] = ddth  # ZZ_j θ̈_j
        col = n
        gx, gy = self.gravity
        l = self.lengths
        for k in range(0 if self.has_gravity else 1, n):  # MX_k (0-based k; k = 0 only under gravity)
            for j in range(k):  # rows j < k: W_jk = l_j w_k
                f[:, j, col] = l[j] * term[:, j, k]
            f[:, k, col] = term[:, k, :k] @ l[:k]  # row k: Σ_{j<k} W_kj = l_j w_k
            if self.has_gravity:
                f[:, k, col] += gx * np.sin(th[:, k]) - gy * np.cos(th[:, k])
            col += 1
        y = np.zeros((big_n, n, self.size))
        y[:, :, : self.n_inertial] = np.cumsum(f[:, ::-1, :], axis=1)[:, ::-1, :]  # τ = Sᵀ F
        idx = np.arange(n)
        y[:, idx, self.n_inertial + idx] = dq
        y[:, idx, self.n_inertial + n + idx] = np.tanh(dq / self.coulomb_velocity)
        return y

    def parameters(self, arm: PlanarArm, viscous: np.ndarray | None = None,
                   coulomb: np.ndarray | None = None) -> np.ndarray:
        """π (p,) of a physical arm (its lengths must be these) and friction (zeros if not given)."""
        if not np.allclose(arm.lengths, self.lengths, rtol=0, atol=1e-12):
            raise ValueError(f"arm lengths {arm.lengths.tolist()} are not the base set's "
                             f"{self.lengths.tolist()}")
        n = self.n
        zz = arm.inertias + np.diag(arm.W)  # W_jj = Σ_i m_i a_ij²
        mx = arm.w if self.has_gravity else arm.w[1:]
        zero = np.zeros(n)
        fv = zero if viscous is None else np.asarray(viscous, dtype=float)
        fc = zero if coulomb is None else np.asarray(coulomb, dtype=float)
        return np.concatenate([zz, mx, fv, fc])

    def torques(self, pi: np.ndarray, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """τ (N, n) of π at N states."""
        return self.regressor(q, dq, ddq) @ np.asarray(pi, dtype=float)

    def mass_matrix(self, pi: np.ndarray, q: np.ndarray) -> np.ndarray:
        """M(q) (n, n) of the base parameters (friction ignored): column j is τ at q̈ = e_j, q̇ = 0."""
        n = self.n
        q = np.broadcast_to(np.asarray(q, dtype=float), (n, n))
        zero = np.zeros((n, n))
        y = self.regressor(q, zero, np.eye(n))
        pi = np.asarray(pi, dtype=float).copy()
        pi[self.n_inertial:] = 0.0
        g = self.regressor(q[:1], zero[:1], zero[:1])[0] @ pi  # gravity at q, taken back out
        return (y @ pi - g).T
