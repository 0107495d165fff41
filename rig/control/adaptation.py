"""The adaptive law of eq. (13) with its projection onto the ball ‖Θ‖ ≤ M_θ, discretised by explicit Euler.

Readings (the paper leaves them open, docs/design.md):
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
        self._m_sq = self.m_theta * self.m_theta
        self._m_sq_in = self._m_sq * (1.0 - 1e-12)  # "‖Θ‖ = M_θ" after the clamp, up to rounding
        self.theta = np.zeros((self.n, self.p))
        self._norm_sq = 0.0
        self._inv_rate_list = self._inv_rate.tolist()
        self._c_col = np.zeros((self.n, 1))
        self._c_flat = self._c_col.reshape(self.n)
        self._theta_flat = self.theta.reshape(-1)  # a view: Θ is only ever changed in place
        self._inc = np.zeros((self.n, self.p))
        self._tmp = np.zeros((self.n, self.p))
        self._tmp_n = np.zeros(self.n)
        self.projected = False  # branch 2 taken on the last step
        self.clamped = False  # the post-step clamp moved Θ on the last step

    def c_params(self) -> dict[str, object]:
        """Eq. (13)'s rates (as their inverses) and the ball of the projection, by the names law.c uses."""
        return {"inv_rate": tuple(self._inv_rate_list), "m_theta": self.m_theta, "m_sq": self._m_sq,
                "m_sq_in": self._m_sq_in}

    def reset(self) -> None:
        self.theta.fill(0.0)
        self._norm_sq = 0.0
        self.projected = False
        self.clamped = False

    def set_theta(self, theta: np.ndarray) -> None:
        """Start from a given Θ (tests, warm starts); it must lie in the ball."""
        theta = np.asarray(theta, dtype=float).reshape(self.n, self.p)
        norm = float(np.linalg.norm(theta))
        if norm > self.m_theta * (1.0 + 1e-12):
            raise ValueError(f"initial ||Theta|| = {norm:.6g} exceeds m_theta = {self.m_theta:.6g}")
        self.theta[:] = theta
        self._norm_sq = norm * norm

    @property
    def norm(self) -> float:
        return math.sqrt(self._norm_sq)

    def output(self, xi: np.ndarray, out: np.ndarray) -> np.ndarray:
        """ΞΘ (n,) into `out`: joint k's estimate is ξ · Θ_k."""
        return np.matmul(self.theta, xi, out=out)

    def rate(self, xi: np.ndarray, l_x2: np.ndarray) -> np.ndarray:
        """Θ̇ of eq. (13) for the shared block row ξ (p,) and L x̄2 (n,) (a new array)."""
        g = -(self._inv_rate * np.asarray(l_x2))[:, None] * xi  # g = −R⁻¹ΞᵀL x̄2: block k = −(L_k x̄2/ρ_k) ξ
        self.projected = False
        if self._norm_sq >= self._m_sq_in:
            radial = float(np.vdot(self.theta, g))
            if radial > 0.0:  # on the ball and heading out: remove the R-weighted radial part
                r_inv_theta = self._inv_rate_col * self.theta
                g -= r_inv_theta * (radial / float(np.vdot(self.theta, r_inv_theta)))
                self.projected = True
        return g

    def step(self, xi: np.ndarray, l_x2: np.ndarray, dt: float, out: np.ndarray | None = None) -> None:
        """ΞΘ into `out` (if given) with the current Θ, then one explicit Euler step Θ += dt Θ̇ of
        eq. (13) and the clamp to ‖Θ‖ ≤ M_θ.

        The same rate as `rate`, arranged for the 1 ms cycle: with c_k = −dt L_k x̄2 / ρ_k the increment
        is the outer product c ξᵀ, and dt Θᵀg = Σ_k c_k (Θ_k · ξ) reuses ΞΘ.
        """
        theta = self.theta
        est = np.dot(theta, xi, out=self._tmp_n if out is None else out)
        inv_rate = self._inv_rate_list
        if len(l_x2) != len(inv_rate):
            raise ValueError(f"L x2 has {len(l_x2)} entries for {len(inv_rate)} joint blocks")
        c = [-dt * inv_rate[k] * l_x2[k] for k in range(len(inv_rate))]  # c_k = −dt L_k x̄2 / ρ_k
        self._c_flat[:] = c  # one copy into the column c ξᵀ is made of
        inc = self._inc
        np.multiply(self._c_col, xi, out=inc)  # dt g
        self.projected = False
        if self._norm_sq >= self._m_sq_in:
            radial = sum(ck * ek for ck, ek in zip(c, est.tolist(), strict=True))  # dt Θᵀg
            if radial > 0.0:  # on the ball heading out: branch 2
                r_inv_theta = self._tmp
                np.multiply(self._inv_rate_col, theta, out=r_inv_theta)
                r_inv_theta *= radial / float(np.vdot(theta, r_inv_theta))
                inc -= r_inv_theta
                self.projected = True
        theta += inc
        norm_sq = float(np.dot(self._theta_flat, self._theta_flat))
        self.clamped = norm_sq > self._m_sq
        if self.clamped:
            theta *= self.m_theta / math.sqrt(norm_sq)
            norm_sq = self._m_sq
        self._norm_sq = norm_sq


def loop_resonance(gain: float, a_l: float, k0: float) -> tuple[float, float]:
    """(f Hz, ζ) of the loop that eq. (13) closes around the reduced error x2 (docs/control.md).

    With Θ̇_k = −ρ_k⁻¹ ξ L_k x2 the estimate's push along the rule, LᵀΞΘ, changes at −(Σ_k |ξ|² L_k²/ρ_k) x2:
    integral feedback on x2 with gain `gain` = Σ_k |ξ|² L_k² / ρ_k (ξ and L taken as slowly varying).
    With the reduced inertia A_L and the damping k0 of eq. (14), A_L ẍ2 + k0 ẋ2 + gain·x2 = (the
    disturbance's derivative): a second-order loop of natural frequency √(gain/A_L) and damping
    k0 / (2√(gain·A_L)). A lightly damped resonance inside τd's band amplifies the disturbance.
    """
    if not (gain > 0 and a_l > 0 and k0 >= 0):
        raise ValueError(f"loop_resonance needs gain > 0, a_l > 0, k0 >= 0, got {gain}, {a_l}, {k0}")
    omega = math.sqrt(gain / a_l)
    return omega / (2.0 * math.pi), k0 / (2.0 * math.sqrt(gain * a_l))
