"""Shared pieces of the estimation tests: the estimators under test and the linear-filter bounds.

The error bounds of the tests come from one argument. Every estimator but Levant's is linear and
time-invariant on a regular grid: v̂_k = Σ_j h_j q(t_k − j T), with h its impulse response. If it is exact
for polynomials of degree ≤ d, then by Taylor's theorem about t_k
    |v̂_k − q̇(t_k)| ≤ max|q^(d+1)| / (d+1)! · Σ_j |h_j| (j T)^(d+1)                    (bias)
and a quantisation error e_j ∈ [0, Δ) in every sample adds at most (Σh = 0)
    |Σ_j h_j e_j| ≤ Δ/2 · Σ_j |h_j|                                                      (quantisation).
A reset to (q0, q̇0) is the steady state of having followed q0 + q̇0 (t − t0) for ever, so the bound holds
from the first sample for motions whose virtual past (that line) is as smooth as the Taylor step needs.
h is measured from the estimator itself; the exactness tests check, independently, that it is exact to d.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from types import SimpleNamespace

import numpy as np
import pytest

from rig.config.estimation import EstimationConfig
from rig.estimation import Estimator, make_estimator
from rig.loading import load_config

RATE = 1000.0
PERIOD = 1.0 / RATE
FINE = 2.0 * math.pi / 98304  # the default encoder: 4096 counts x gear 24
COARSE = 2.0 * math.pi / 2000


@dataclass(frozen=True)
class Spec:
    """An estimator under test: how to build it for n joints, and the polynomial degree it is exact for."""

    name: str
    build: Callable[[int], Estimator]
    degree: int


def _configured(method: str, **section: object) -> Callable[[int], Estimator]:
    base = load_config().estimation
    update: dict[str, object] = {"method": method, "rest_window_s": 0.0}  # the rest logic is tested apart
    if section:
        update[method] = getattr(base, method).model_copy(update=section)
    cfg = base.model_copy(update=update)
    # Fed no torque (update(q, t)), the observer is linear: its model is never called (any will do).
    model = (lambda q, dq, tau: [0.0] * len(q)) if method == "observer" else None
    return lambda n: make_estimator(cfg, n, RATE, model=model)


LINEAR = (
    Spec("backward", _configured("backward"), 1),
    Spec("butterworth", _configured("butterworth"), 1),
    Spec("savgol", _configured("savgol"), 2),
    Spec("savgol-p3", _configured("savgol", polyorder=3, window_s=0.040), 3),
    Spec("tracking-o3", _configured("tracking"), 2),
    Spec("tracking-o2-odrive", _configured("tracking", order=2, bandwidth_hz=1000.0 / (2 * math.pi)), 1),
    Spec("observer", _configured("observer"), 2),  # fed no torque: its model-free, linear form
)


@pytest.fixture(params=LINEAR, ids=lambda s: s.name)
def linear(request: pytest.FixtureRequest) -> Spec:
    return request.param


def default_estimation() -> EstimationConfig:
    return load_config().estimation


@cache
def impulse_response(spec: Spec, length: int = 3000) -> np.ndarray:
    """h_j, j = 0..length-1, at the nominal period: reset at 0, a unit sample at step 1, zeros after.

    Cached: the result is read-only by convention.
    """
    est = spec.build(1)
    est.reset(np.zeros(1), 0.0)
    h = np.empty(length)
    for k in range(1, length + 1):
        h[k - 1] = est.update(np.array([1.0 if k == 1 else 0.0]), k * PERIOD)[0]
    # The tail must have died out, or the sums below would be truncated.
    assert np.abs(h[-200:]).sum() < 1e-12 * np.abs(h).sum()
    return h


def weight_matrix(spec: Spec, times: np.ndarray) -> np.ndarray:
    """W[k, j]: weight of sample j (j = 0 the reset value) in v̂_k, on any time grid.

    The estimators are vectorised over joints and linear, so joint j fed a unit sample at step j (and
    zeros elsewhere) gives column j in one pass.
    """
    n = times.size
    est = spec.build(n)
    eye = np.eye(n)
    rows = np.empty((n, n))
    est.reset(eye[0], float(times[0]))
    rows[0] = est.velocity
    for k in range(1, n):
        rows[k] = est.update(eye[k], float(times[k]))
    return rows


def linear_bound(h: np.ndarray, degree: int, max_derivative: float, resolution: float) -> float:
    """The bias + quantisation bound of the module docstring (plus float rounding, 1e-9 rad/s)."""
    lag_powers = (np.arange(h.size) * PERIOD) ** (degree + 1)
    bias = max_derivative / math.factorial(degree + 1) * float(np.abs(h) @ lag_powers)
    return bias + 0.5 * resolution * float(np.abs(h).sum()) + 1e-9


def quantise(q: np.ndarray, resolution: float, rng: np.random.Generator) -> np.ndarray:
    """A quadratic decoder's reading: the count below, each joint at a random phase against the counts."""
    if resolution == 0.0:
        return q.copy()
    phase = rng.uniform(0.0, resolution, size=q.shape[-1])
    return np.floor((q + phase) / resolution) * resolution - phase


def run(est: Estimator, t: np.ndarray, q: np.ndarray, dq0: np.ndarray | None = None) -> np.ndarray:
    """Reset on the first sample (at dq0, default rest), update on the others; the velocities (N, n)."""
    out = np.empty_like(q)
    est.reset(q[0], float(t[0]), dq0)
    out[0] = est.velocity
    for k in range(1, t.size):
        out[k] = est.update(q[k], float(t[k]))
    return out


@pytest.fixture(scope="session")
def kit() -> SimpleNamespace:
    """The helpers above, for the test modules (which cannot import conftest under importlib mode)."""
    return SimpleNamespace(
        RATE=RATE,
        PERIOD=PERIOD,
        FINE=FINE,
        COARSE=COARSE,
        LINEAR=LINEAR,
        Spec=Spec,
        configured=_configured,
        default_estimation=default_estimation,
        impulse_response=impulse_response,
        weight_matrix=weight_matrix,
        linear_bound=linear_bound,
        quantise=quantise,
        run=run,
    )
