"""The adaptive law of eq. (13) with its projection onto the ball ‖Θ‖ ≤ M_θ, discretised by explicit Euler.

Readings (the paper leaves them open, DESIGN.md):
- ρ: Table 3 prints a 3 × 3 diagonal although Θ has 21 (NN) or 81 (fuzzy) entries. We read ρ_k as one
  rate per joint block Θ_k, used as a divisor as eq. (13)'s ρ⁻¹: R = diag(ρ_1 I_p, …, ρ_n I_p).
- M_θ bounds the Euclidean norm of the whole Θ = [Θ1ᵀ … Θnᵀ]ᵀ (eq. (13) tests ‖Θ‖ = M_θ; Section 5's
  ΘᵀΘ ≤ M_θ is the same set with M_θ² in its place).

With g = −R⁻¹ ΞᵀL x̄2 the unprojected rate and s = x̄2ᵀ LᵀΞΘ:
  branch 1: Θ̇ = g                            if ‖Θ‖ < M_θ or Θᵀg ≤ 0 (inside, or on the ball heading in)
  branch 2: Θ̇ = g − R⁻¹Θ (Θᵀg)/(ΘᵀR⁻¹Θ)       on the ball heading out (Θᵀg > 0)
With equal ρ_k = ρ this is eq. (13) as printed: Θᵀg = −s/ρ, so Θᵀg > 0 ⟺ s < 0, and the correction is
+ρ⁻¹ s Θ/‖Θ‖². With unequal rates the printed correction would not keep ΘᵀΘ̇ = 0; the R-weighted one above
does (Θᵀ Θ̇ = Θᵀg − Θᵀg = 0) and is the projection for which the proof's V = ½Θ̃ᵀRΘ̃ still decreases.
An Euler step along the tangent still leaves the ball by O(dt²), so each step ends with a clamp to it.
"""

from __future__ import annotations

import math

import numpy as np


class AdaptiveLaw:
    """Θ (n, p) for n joint blocks of p parameters; `step` applies eq. (13) for one period."""

    def __init__(self, rates: tuple[float, ...], n_features: int, m_theta: float) -> None:
        if any(r <= 0 for r in rates):
            raise ValueError(f"adaptation rates rho must be > 0, got {rates}")
        if m_theta <= 0:
            raise ValueError(f"m_theta must be > 0, got {m_theta}")
        self.n = len(rates)
        self.p = n_features
        self.m_theta = float(m_theta)
        self._inv_rate = np.array([1.0 / r for r in rates])
        self._inv_rate_col = self._inv_rate[:, None]
        self.theta = np.zeros((self.n, self.p))
        self._rate = np.zeros((self.n, self.p))
        self._tmp = np.zeros((self.n, self.p))
        self.projected = False  # branch 2 taken on the last step
        self.clamped = False  # the post-step clamp moved Θ on the last step

    def reset(self) -> None:
        self.theta.fill(0.0)
        self._rate.fill(0.0)
        self.projected = False
        self.clamped = False

    def set_theta(self, theta: np.ndarray) -> None:
        """Start from a given Θ (tests, warm starts); it must lie in the ball."""
        theta = np.asarray(theta, dtype=float).reshape(self.n, self.p)
        norm = float(np.linalg.norm(theta))
        if norm > self.m_theta * (1.0 + 1e-12):
            raise ValueError(f"initial ||Theta|| = {norm:.6g} exceeds m_theta = {self.m_theta:.6g}")
        self.theta[:] = theta

    @property
    def norm(self) -> float:
        return math.sqrt(float(np.vdot(self.theta, self.theta)))

    def output(self, xi: np.ndarray, out: np.ndarray) -> np.ndarray:
        """ΞΘ (n,) into `out`: joint k's estimate is ξ · Θ_k."""
        return np.matmul(self.theta, xi, out=out)

    def rate(self, xi: np.ndarray, l_x2: np.ndarray) -> np.ndarray:
        """Θ̇ of eq. (13) for the shared block row ξ (p,) and L x̄2 (n,); a view valid until the next call."""
        g = self._rate
        np.multiply((self._inv_rate * l_x2)[:, None], xi, out=g)
        np.negative(g, out=g)  # g = −R⁻¹ ΞᵀL x̄2, block k = −(L_k x̄2 / ρ_k) ξ
        theta = self.theta
        norm_sq = float(np.vdot(theta, theta))
        self.projected = False
        if norm_sq >= self.m_theta * self.m_theta * (1.0 - 1e-12):
            radial = float(np.vdot(theta, g))
            if radial > 0.0:  # on the ball and heading out: remove the R-weighted radial part
                tmp = self._tmp
                np.multiply(self._inv_rate_col, theta, out=tmp)  # R⁻¹Θ
                weighted = float(np.vdot(theta, tmp))  # ΘᵀR⁻¹Θ > 0
                tmp *= radial / weighted
                g -= tmp
                self.projected = True
        return g

    def step(self, xi: np.ndarray, l_x2: np.ndarray, dt: float) -> None:
        """One explicit Euler step of eq. (13), then the clamp to ‖Θ‖ ≤ M_θ."""
        g = self.rate(xi, l_x2)
        g *= dt
        self.theta += g
        norm = self.norm
        self.clamped = norm > self.m_theta
        if self.clamped:
            self.theta *= self.m_theta / norm
