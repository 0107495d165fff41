"""M(q), C(q, q̇), G(q) of eq. (1) for a planar serial arm of n revolute links.

Closed form in absolute link angles θ = S q (S lower triangular ones, θ_i = q_1 + … + q_i). The centre of
mass of link i sits at p_i = Σ_j a_ij e(θ_j) with a_ij = l_j (j < i), r_i (j = i), 0 (j > i), so

    H(θ) = W ∘ cos(θ_j − θ_k) + diag(I),   W = Σ_i m_i a_i a_iᵀ (constant),
    C_θ(θ, θ̇)_jk = W_jk sin(θ_j − θ_k) θ̇_k   (the Christoffel form: Ḣ − 2C_θ is skew),
    G_θ_j = −w_j (−g_x sin θ_j + g_y cos θ_j),  w_j = Σ_i m_i a_ij,

and, θ being linear in q, M = SᵀHS, C = SᵀC_θS, G = SᵀG_θ keep symmetry and skewness.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rig.config import RigConfig


class PlanarArm:
    """A planar arm: links (mass, inertia about the centre of mass, length, centre-of-mass distance)."""

    def __init__(
        self,
        masses: Sequence[float],
        inertias: Sequence[float],
        lengths: Sequence[float],
        coms: Sequence[float],
        gravity: Sequence[float] = (0.0, 0.0),
    ) -> None:
        m = np.asarray(masses, dtype=float)
        n = m.size
        for name, v in (("inertias", inertias), ("lengths", lengths), ("coms", coms)):
            if len(v) != n:
                raise ValueError(f"{name} has {len(v)} entries, expected one per link ({n})")
        if len(gravity) != 2:
            raise ValueError(f"gravity must be (g_x, g_y), got {tuple(gravity)}")
        self.n = n
        self.masses = m
        self.inertias = np.asarray(inertias, dtype=float)
        self.lengths = np.asarray(lengths, dtype=float)
        self.coms = np.asarray(coms, dtype=float)
        self.gravity = np.asarray(gravity, dtype=float)
        a = np.tril(np.broadcast_to(self.lengths, (n, n))).copy()  # a[i, j] = l_j for j <= i ...
        a[np.diag_indices(n)] = self.coms  # ... and r_i on the diagonal
        self.W = (a.T * m) @ a  # W_jk = Σ_i m_i a_ij a_ik
        self.w = m @ a  # w_j = Σ_i m_i a_ij, first mass moments
        self.S = np.tril(np.ones((n, n)))
        self._diag_i = np.diag(self.inertias)
        self.has_gravity = bool(np.any(self.gravity != 0.0))

    @classmethod
    def from_config(cls, cfg: RigConfig, *, true_plant: bool = False) -> PlanarArm:
        """The nominal arm of Table 2, or with `true_plant` the simulated one (cfg.plant's factors)."""
        links = cfg.arm.links
        masses = [lk.mass for lk in links]
        inertias = [lk.inertia for lk in links]
        if true_plant:
            masses = [m * f for m, f in zip(masses, cfg.plant.mass_factors, strict=True)]
            inertias = [i * f for i, f in zip(inertias, cfg.plant.inertia_factors, strict=True)]
        return cls(masses, inertias, [lk.length for lk in links], [lk.com for lk in links], cfg.arm.gravity)

    def _theta(self, q: np.ndarray) -> np.ndarray:
        return np.cumsum(q)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q) (n, n), symmetric positive definite."""
        th = self._theta(q)
        h = self.W * np.cos(th[:, None] - th[None, :]) + self._diag_i
        m = self.S.T @ h @ self.S
        m += m.T  # exactly symmetric (the products round differently above and below the diagonal)
        m *= 0.5
        return m

    def coriolis_matrix(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """C(q, q̇) (n, n) in Christoffel form, so that Ṁ − 2C is skew-symmetric."""
        th = self._theta(q)
        dth = self._theta(dq)
        c_th = self.W * np.sin(th[:, None] - th[None, :]) * dth[None, :]
        return self.S.T @ c_th @ self.S

    def gravity_torque(self, q: np.ndarray) -> np.ndarray:
        """G(q) (n,) = ∂V/∂q; zeros in a horizontal plane."""
        if not self.has_gravity:
            return np.zeros(self.n)
        th = self._theta(q)
        gx, gy = self.gravity
        g_th = -self.w * (-gx * np.sin(th) + gy * np.cos(th))
        return self.S.T @ g_th

    def kinetic_energy(self, q: np.ndarray, dq: np.ndarray) -> float:
        """½ q̇ᵀM(q)q̇, J."""
        dq = np.asarray(dq, dtype=float)
        return 0.5 * float(dq @ self.mass_matrix(q) @ dq)

    def potential_energy(self, q: np.ndarray) -> float:
        """V(q) = −Σ m_i g·p_i, J (zero at the origin of the base frame)."""
        th = self._theta(np.asarray(q, dtype=float))
        gx, gy = self.gravity
        return -float(self.w @ (gx * np.cos(th) + gy * np.sin(th)))

    def inverse_dynamics(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """M q̈ + C q̇ + G (n,): the torque that produces ddq with no contact force, eq. (1)."""
        return self.mass_matrix(q) @ ddq + self.coriolis_matrix(q, dq) @ dq + self.gravity_torque(q)
