"""Each estimator on motions with known derivatives, exact and quantised, within derived bounds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rig.estimation import LevantDifferentiator

N_JOINTS = 3


def impulse(kit, spec) -> np.ndarray:
    return kit.impulse_response(spec)


# --- exactness: the premise of every bound -------------------------------------------------------------
def test_impulse_response_moments_say_exact_to_its_degree(kit, linear):
    """Exact for degree d  <=>  Σh = 0, Σh·(−jT) = 1, Σh·(jT)^m = 0 for 2 <= m <= d; and not for d + 1."""
    h = impulse(kit, linear)
    lag = np.arange(h.size) * kit.PERIOD
    scale = np.abs(h).sum()
    assert abs(h.sum()) <= 1e-12 * scale
    assert float(h @ -lag) == pytest.approx(1.0, abs=1e-9)
    for m in range(2, linear.degree + 1):
        assert abs(float(h @ lag**m)) <= 1e-9 * float(np.abs(h) @ lag**m)
    m = linear.degree + 1
    assert abs(float(h @ lag**m)) > 1e-6 * float(np.abs(h) @ lag**m)


def test_exact_on_noise_free_polynomials(kit, linear):
    """A polynomial of degree <= d is differentiated exactly once the reset's (linear) past is forgotten.

    Tolerance: float rounding only, 1e-9 rad/s (|q| ~ 1 rad, weights ~ 1/T = 1e3, sums of ~100 terms).
    """
    t = np.arange(1500) * kit.PERIOD
    coeffs = np.array([0.3, -0.2, 0.5, 0.4])[: linear.degree + 1]  # q = Σ c_i t^i, same on every joint
    q = np.polynomial.polynomial.polyval(t, coeffs)[:, None] * np.ones(N_JOINTS)
    dq = np.polynomial.polynomial.polyval(t, np.polynomial.polynomial.polyder(coeffs))[:, None]
    v = kit.run(linear.build(N_JOINTS), t, q, dq0=dq[0] * np.ones(N_JOINTS))
    # 0.5 s: the longest memory here (tracking at 30 Hz) has decayed by exp(-94) by then.
    np.testing.assert_allclose(v[500:], np.broadcast_to(dq[500:], v[500:].shape), rtol=0, atol=1e-9)


# --- quantised motions ---------------------------------------------------------------------------------
def _ramp(t):
    v = 0.2
    return 0.1 + v * t, np.full_like(t, v), {1: 0.0, 2: 0.0}


def _sinusoid(t):
    a, w = 0.02, 2.0 * math.pi * 2.0
    # sin starts with q'' = 0, so its virtual past (a line) is C²: the degree-2 Taylor step is valid.
    return 0.4 + a * np.sin(w * t), a * w * np.cos(w * t), {1: a * w**2, 2: a * w**3}


def _quintic(t):
    dq, dur = 0.5, 2.0  # the reference's shape, twice as fast
    s = t / dur
    q = 0.2 + dq * s**3 * (10 - 15 * s + 6 * s * s)
    v = dq * s * s * (30 - 60 * s + 30 * s * s) / dur
    # max |q''| = 10/√3 Δq/T², max |q'''| = 60 Δq/T³ (at the ends); from rest, its past is C².
    return q, v, {1: 10 / math.sqrt(3) * dq / dur**2, 2: 60 * dq / dur**3}


MOTIONS = {"ramp": (_ramp, 1.0), "sinusoid": (_sinusoid, 1.0), "quintic": (_quintic, 2.0)}


@pytest.mark.parametrize("resolution_name", ["exact", "default", "coarse"])
@pytest.mark.parametrize("motion", list(MOTIONS))
def test_quantised_motion_within_derived_bound(kit, linear, motion, resolution_name):
    resolution = {"exact": 0.0, "default": kit.FINE, "coarse": kit.COARSE}[resolution_name]
    make, duration = MOTIONS[motion]
    t = np.arange(round(duration * kit.RATE) + 1) * kit.PERIOD
    q, dq, derivs = make(t)
    q = q[:, None] * np.ones(N_JOINTS)
    qm = kit.quantise(q, resolution, np.random.default_rng(7))
    v = kit.run(linear.build(N_JOINTS), t, qm, dq0=np.full(N_JOINTS, dq[0]))
    degree = min(linear.degree, 2)  # the motions' virtual pasts are C² (see the motions), so cap at 2
    bound = kit.linear_bound(impulse(kit, linear), degree, derivs[degree], resolution)
    err = np.abs(v - dq[:, None]).max()
    assert err <= bound, f"max error {err:.3g} rad/s > bound {bound:.3g} rad/s"


def test_filters_reduce_worst_case_quantisation_error(kit, linear):
    """Δ/2·Σ|h| against the backward difference's Δ/T: every filter here must do better."""
    gain = 0.5 * np.abs(impulse(kit, linear)).sum() * kit.PERIOD
    if linear.name == "backward":
        assert gain == pytest.approx(1.0)
    else:
        assert gain < 0.5


def test_default_meets_the_goal_on_white_quantisation_noise(kit):
    """The brief's goal, for the configured default, under the usual model of quantisation noise.

    A joint moving a few counts per sample sees errors e ~ U[0, Δ) independent from sample to sample, so
    the noise RMS is σ·sqrt(Σh²) against the backward difference's σ·√2/T: the ratio must be <= 1/5. The
    lag is the delay τ with v̂ ≈ q̇(t − τ) on a constant acceleration: τ = −Σ h_j (jT)²/2, at most 2 ms.
    """
    method = kit.default_estimation().method
    spec = next(s for s in kit.LINEAR if s.name == method)
    h = impulse(kit, spec)
    ratio = math.sqrt(float(h @ h)) * kit.PERIOD / math.sqrt(2.0)
    lag = -float(h @ (np.arange(h.size) * kit.PERIOD) ** 2) / 2.0
    assert ratio <= 0.2
    assert abs(lag) <= 2e-3


def test_acceleration_where_the_method_gives_it(kit):
    """Tracking order 3, the observer and Savitzky–Golay p >= 2 estimate q̈ too: exact on a parabola
    (rounding: 1e-6 rad/s², the acceleration weights being ~1/T² = 1e6 times the float error of q)."""
    t = np.arange(800) * kit.PERIOD
    q = (0.1 + 0.2 * t + 0.75 * t * t)[:, None] * np.ones(2)
    for spec in kit.LINEAR:
        est = spec.build(2)
        kit.run(est, t, q, dq0=np.full(2, 0.2))
        if spec.name in ("savgol", "savgol-p3", "tracking-o3", "observer"):
            np.testing.assert_allclose(est.acceleration, 1.5, atol=1e-6)
        else:
            assert est.acceleration is None


# --- Levant (not linear: its own bound) ----------------------------------------------------------------
@pytest.mark.parametrize("lipschitz", [5.0, 20.0])
@pytest.mark.parametrize("resolution_name", ["exact", "default", "coarse"])
@pytest.mark.parametrize("motion", list(MOTIONS))
def test_levant_within_its_accuracy(kit, motion, resolution_name, lipschitz):
    """Levant (1998): for |q̈| <= L, sampled at h with measurement noise ε, |z1 − q̇| <= μ1 L h + μ2 sqrt(L ε).

    The sign term moves z1 by λ0 L h per step and the discrete limit cycle spans a few such steps: μ1 = 6 λ0;
    the square-root term balances at |e| ~ ε, giving μ2 = 2 λ1, with ε = Δ for a quantised angle.
    """
    resolution = {"exact": 0.0, "default": kit.FINE, "coarse": kit.COARSE}[resolution_name]
    make, duration = MOTIONS[motion]
    t = np.arange(round(duration * kit.RATE) + 1) * kit.PERIOD
    q, dq, derivs = make(t)
    assert derivs[1] <= lipschitz  # the theorem's premise
    qm = kit.quantise(q[:, None] * np.ones(N_JOINTS), resolution, np.random.default_rng(7))
    lam0, lam1 = 1.1, 1.5
    est = LevantDifferentiator(N_JOINTS, kit.PERIOD, lipschitz, lam0, lam1)
    v = kit.run(est, t, qm, dq0=np.full(N_JOINTS, dq[0]))
    bound = 6 * lam0 * lipschitz * kit.PERIOD + 2 * lam1 * math.sqrt(lipschitz * resolution)
    assert np.abs(v - dq[:, None]).max() <= bound
