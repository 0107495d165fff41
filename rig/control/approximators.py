"""The adaptive intelligent systems of Section 5: F̂(xe, Θ) = Ξ(xe) Θ.

In Sections 7.1.1 and 7.1.2 every joint's estimator reads the same input with the same structure, so Ξ
is block diagonal with one shared row ξ(xe)ᵀ in every block: Ξ = diag(ξᵀ, …, ξᵀ) (n × n·p). The law
never builds Ξ: it keeps Θ as an (n, p) array, one row per joint block, so ΞΘ = Θ ξ and ΞᵀLx̄2 is the
outer product (L x̄2) ξᵀ. `block_diagonal` builds the full Ξ for tests and documentation only.

Both approximators fill a preallocated ξ in place (this runs every 1 ms cycle) and return it; the caller
must not keep the array across calls.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from rig.config.control import FuzzyConfig, NeuralConfig


class Approximator(Protocol):
    """The regressor of one joint block; all joints share it (block-diagonal Ξ)."""

    name: str
    n_features: int

    def c_params(self) -> dict[str, object]:
        """Its constants by the names the compiled law uses."""
        ...

    def features(self, q1: float, dq1: float, qd1: float, dqd1: float, ddqd1: float) -> np.ndarray:
        """ξ(xe) (n_features,), from the reduced coordinate and its reference (SI units)."""
        ...


def block_diagonal(xi: np.ndarray, n: int) -> np.ndarray:
    """The full Ξ (n × n·p) of Section 5 from the shared block row ξ (p,)."""
    p = xi.shape[0]
    out = np.zeros((n, n * p))
    for k in range(n):
        out[k, k * p : (k + 1) * p] = xi
    return out


class NeuralApproximator:
    """Section 7.1.1: one hidden layer of tanh neurons per joint, linear output weights Θ_k.

    Neuron j reads tanh(w · xe + b_j) with xe = [q1, q̇1, qd1, q̇d1, q̈d1]; the printed weights
    [1 1 −1 −1 −1] make w · xe = x̃1 + x̃̇1 − q̈d1, an input "related to the error values" as the text says.
    """

    name = "neural"

    def __init__(self, cfg: NeuralConfig) -> None:
        self._w = tuple(float(v) for v in cfg.input_weights)
        self._b = np.array(cfg.biases, dtype=float)
        self.n_features = self._b.shape[0]
        self._xi = np.empty(self.n_features)

    def c_params(self) -> dict[str, object]:
        """Its constants by the names law.c uses."""
        return {"input_weights": self._w, "biases": tuple(float(b) for b in self._b)}

    def features(self, q1: float, dq1: float, qd1: float, dqd1: float, ddqd1: float) -> np.ndarray:
        w = self._w
        s = w[0] * q1 + w[1] * dq1 + w[2] * qd1 + w[3] * dqd1 + w[4] * ddqd1
        np.add(self._b, s, out=self._xi)
        np.tanh(self._xi, out=self._xi)
        return self._xi


def shoulder_triangle(u: float, half_width: float) -> tuple[float, float, float]:
    """Memberships (negative, zero, positive) of u on a universe ±half_width, as drawn in Fig. 13.

    Three sets whose peaks sit at −U, 0 and +U: a triangle for "zero" with feet at ±U, and two shoulders
    that are 1 beyond ±U (an error outside the universe stays fully "negative"/"positive"). They sum to 1
    everywhere, so every input fires at least one rule and the normalisation never divides by zero.
    """
    r = u / half_width
    if r <= -1.0:
        return 1.0, 0.0, 0.0
    if r >= 1.0:
        return 0.0, 0.0, 1.0
    if r < 0.0:
        return -r, 1.0 + r, 0.0
    return 0.0, 1.0 - r, r


class FuzzyApproximator:
    """Section 7.1.2: a first-order Takagi–Sugeno system per joint on u1 = q̃1, u2 = q̃̇1 (rad, rad/s).

    9 rules (3 × 3, product t-norm), consequent y_i = θ_i0 + θ_i1 u1 + θ_i2 u2, normalised firing
    strengths w_i = μ_i / Σμ; so ξ = [w1, w1 u1, w1 u2, …, w9, w9 u1, w9 u2] (27 per joint) and Θ_k is
    ordered [θ10 θ11 θ12 … θ90 θ91 θ92] as printed. Rule i = 3a + b pairs set a of u1 with set b of u2
    (0 = negative, 1 = zero, 2 = positive).
    """

    name = "fuzzy"
    n_rules = 9

    def __init__(self, cfg: FuzzyConfig) -> None:
        self.position_universe = math.radians(cfg.position_universe_deg)
        self.velocity_universe = math.radians(cfg.velocity_universe_deg_s)
        self.n_features = 3 * self.n_rules
        self._xi = np.zeros(self.n_features)
        self._zero_row = [0.0] * self.n_features

    def c_params(self) -> dict[str, object]:
        """Its constants by the names law.c uses."""
        return {"position_universe": self.position_universe, "velocity_universe": self.velocity_universe}

    def features(self, q1: float, dq1: float, qd1: float, dqd1: float, ddqd1: float) -> np.ndarray:
        u1 = q1 - qd1
        u2 = dq1 - dqd1
        a = shoulder_triangle(u1, self.position_universe)
        b = shoulder_triangle(u2, self.velocity_universe)
        # Σμ = (Σa)(Σb), 1 for these sets; divide anyway so that other shapes stay normalised.
        scale = 1.0 / ((a[0] + a[1] + a[2]) * (b[0] + b[1] + b[2]))
        row = self._zero_row.copy()  # ξ as floats, copied into the array once (no numpy item writes)
        for i in range(3):  # at most 2 × 2 rules fire: write only those
            ai = a[i]
            if ai == 0.0:
                continue
            for j in range(3):
                w = ai * b[j]
                if w != 0.0:
                    w *= scale
                    r = 9 * i + 3 * j  # rule 3i + j, 3 entries each
                    row[r] = w
                    row[r + 1] = w * u1
                    row[r + 2] = w * u2
        xi = self._xi
        xi[:] = row
        return xi


def make_approximator(kind: str, neural: NeuralConfig, fuzzy: FuzzyConfig) -> Approximator:
    if kind == "neural":
        return NeuralApproximator(neural)
    if kind == "fuzzy":
        return FuzzyApproximator(fuzzy)
    raise ValueError(f"unknown approximator {kind!r}: expected 'neural' or 'fuzzy'")
