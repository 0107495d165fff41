"""Late and missed cycles, reset at activation, bad samples, and a stopped joint reading exactly zero."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rig.config import ConfigError
from rig.estimation import (
    EstimationError,
    LevantDifferentiator,
    ModelObserver,
    SavitzkyGolay,
    TrackingObserver,
    VelocityEstimator,
    make_estimator,
    tracking_gains,
)
from rig.estimation.factory import rule_model
from rig.loading import load_config

N = 3
GAP_NOISE_MARGIN = 1.1  # a gap may cost at most 10 % more quantisation gain: see the missed-cycle test


def _grid(kit, n: int, missing: list[int]) -> np.ndarray:
    """Sample times of a regular grid of n + len(missing) cycles with the listed cycles missed."""
    t = np.arange(n + len(missing)) * kit.PERIOD
    return np.delete(t, missing)


# --- late and missed cycles ----------------------------------------------------------------------------
@pytest.mark.parametrize("pattern", ["one missed", "two missed", "jitter"])
def test_irregular_intervals_keep_polynomials_exact(kit, linear, pattern):
    """dt doubling (or jittering) must not make a spike: a polynomial of degree <= d stays exact across it.

    A fixed-dt implementation reads 2v on the ramp after a missed cycle. Tolerance: rounding, 1e-9 rad/s.
    """
    if pattern == "jitter":
        rng = np.random.default_rng(3)
        t = np.concatenate(([0.0], np.cumsum(rng.uniform(0.5, 2.5, 1199) * kit.PERIOD)))
    else:
        t = _grid(kit, 1200, [700] if pattern == "one missed" else [700, 701])
    coeffs = np.array([0.3, -0.2, 0.5])[: min(linear.degree, 2) + 1]
    q = np.polynomial.polynomial.polyval(t, coeffs)[:, None] * np.ones(N)
    dq = np.polynomial.polynomial.polyval(t, np.polynomial.polynomial.polyder(coeffs))
    v = kit.run(linear.build(N), t, q, dq0=np.full(N, dq[0]))
    np.testing.assert_allclose(v[500:], np.broadcast_to(dq[500:, None], v[500:].shape), rtol=0, atol=1e-9)


@pytest.mark.parametrize("missing", [[300], [300, 301]])
def test_missed_cycle_does_not_raise_the_noise_gain(kit, linear, missing):
    """The quantisation part of the error near a gap is bounded by Δ/2 Σ_j |W[k, j]| (the estimator is
    linear on any grid; W from conftest.weight_matrix). A missed cycle loses one or two of the ~30 samples'
    worth of memory, so that gain may grow by a few per cent. Then a quantised run must respect it.
    """
    t = _grid(kit, 400, missing)
    w = kit.weight_matrix(linear, t)
    gain = np.abs(w).sum(axis=1)
    regular = gain[200:290].max()
    near = gain[295:].max()
    # GAP_NOISE_MARGIN is a requirement, not a derived bound: docs/estimation.md promises the worst-case
    # quantisation gain near a gap within 10 % of its regular value, i.e. at most 10 % more velocity noise
    # for the few cycles the gap stays in memory. Measured here: backward, butterworth 1.000 (they use the
    # real dt), savgol <= 1.020 (one of 30 or 40 samples refitted), tracking order 3 up to 1.059 (gains
    # recomputed for 2T weigh the newest sample more), the largest.
    assert near <= GAP_NOISE_MARGIN * regular, near / regular
    q = (0.2 + 0.3 * t + 0.4 * t * t)[:, None] * np.ones(N)
    exact = kit.run(linear.build(N), t, q, dq0=np.full(N, 0.3))
    qm = kit.quantise(q, kit.FINE, np.random.default_rng(1))
    v = kit.run(linear.build(N), t, qm, dq0=np.full(N, 0.3))
    assert np.all(np.abs(v - exact) <= 0.5 * kit.FINE * gain[:, None] + 1e-9)


def test_levant_across_a_missed_cycle(kit):
    """Levant integrates a late sample in period-long steps: still within its own accuracy (test_accuracy).

    The bound is test_accuracy's μ1 L h + μ2 sqrt(L ε), μ1 = 6 λ0, μ2 = 2 λ1. The samples are exact, but
    over the gap's first step the new sample is held where the ramp will be only a period later: a
    measurement error ε = |q̇| T for that step.
    """
    lip, lam0, lam1, rate = 20.0, 1.1, 1.5, 0.2
    t = _grid(kit, 1500, [700, 701])
    q = (0.1 + rate * t)[:, None] * np.ones(N)
    v = kit.run(LevantDifferentiator(N, kit.PERIOD, lip, lam0, lam1), t, q, dq0=np.full(N, rate))
    held = rate * kit.PERIOD
    assert np.abs(v - rate).max() <= 6 * lam0 * lip * kit.PERIOD + 2 * lam1 * math.sqrt(lip * held)


def test_tracking_poles_sit_at_the_bandwidth(kit):
    """The corrector gains put every pole of (I − K H) F at exp(−2π f dt), critically damped, for any dt."""
    f = 30.0
    for dt in (kit.PERIOD, 2 * kit.PERIOD, 0.37e-3):
        p = math.exp(-2 * math.pi * f * dt)
        for order in (2, 3):
            g = tracking_gains(order, f, dt)
            F = np.array([[1.0, dt, dt * dt / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])[:order, :order]
            K = np.array(g) / dt ** np.arange(order)
            A = (np.eye(order) - np.outer(K, np.eye(order)[0])) @ F
            # The characteristic polynomial is (z − p)^order; comparing coefficients avoids the
            # ill-conditioning of a repeated root's eigenvalues.
            np.testing.assert_allclose(np.poly(A), np.poly(np.full(order, p)), atol=1e-12)


# --- reset and activation ------------------------------------------------------------------------------
def test_reset_at_activation_gives_no_spike(kit, linear):
    """Run, stop, wait long (a deactivated rig), reset at the new position: the outputs start from 0 and
    the next motion is estimated within the usual bound, as if nothing had run before."""
    est = linear.build(N)
    t = np.arange(300) * kit.PERIOD
    kit.run(est, t, (0.1 + 0.5 * t)[:, None] * np.ones(N), dq0=np.full(N, 0.5))
    t0 = 12.0
    q0 = np.array([0.7, -0.3, 1.1])
    est.reset(q0, t0)
    assert np.all(est.velocity == 0.0)
    # From rest, a ramp in acceleration, q = q0 + j τ³/6: its past (rest) is C² with |q'''| = j and
    # |q''| <= j τ_max; the degree-1 or -2 Taylor bound of conftest applies from the first sample.
    jerk = 2.0
    tau = np.arange(1, 400) * kit.PERIOD
    worst = 0.0
    for k in range(tau.size):
        v = est.update(q0 + jerk * tau[k] ** 3 / 6, t0 + tau[k])
        worst = max(worst, float(np.abs(v - jerk * tau[k] ** 2 / 2).max()))
    degree = min(linear.degree, 2)
    bound = kit.linear_bound(kit.impulse_response(linear), degree, {1: jerk * tau[-1], 2: jerk}[degree], 0.0)
    assert worst <= bound


def test_first_update_without_reset_initialises_at_rest(kit, linear):
    est = linear.build(N)
    v = est.update(np.array([0.1, 0.2, 0.3]), 5.0)
    assert np.all(v == 0.0) and est.t == 5.0


def test_reset_while_moving_takes_the_given_velocity(kit, linear):
    est = linear.build(N)
    est.reset(np.zeros(N), 0.0, dq=np.array([0.1, -0.2, 0.3]))
    np.testing.assert_array_equal(est.velocity, [0.1, -0.2, 0.3])


def test_estimators_follow_the_protocol(kit, linear):
    assert isinstance(linear.build(N), VelocityEstimator)


# --- bad samples: clear errors, state untouched --------------------------------------------------------
@pytest.mark.parametrize(
    ("q", "t", "match"),
    [
        ([0.0, 0.0, 0.0], 0.010, r"t=0\.01 s is not after the previous sample's t=0\.01 s"),
        ([0.0, 0.0, 0.0], 0.005, r"not after the previous sample's t=0\.01 s \(dt=-0\.005 s\)"),
        ([0.0, 0.0, 0.0], math.nan, r"sample time is not finite"),
        ([0.0, 0.0, 0.0], "soon", r"sample time must be a number of seconds, got 'soon'"),
        ([0.0, math.nan, 0.0], 0.011, r"q\[1\] \(joint 2\) at t=0\.011 s is not finite: nan"),
        ([0.0, 0.0, math.inf], 0.011, r"q\[2\] \(joint 3\) at t=0\.011 s is not finite: inf"),
        ([0.0, 0.0], 0.011, r"q at t=0\.011 s has shape \(2,\), expected \(3,\)"),
        ([0.0, 0.0, 0.0], 0.2, r"gap of 0\.19 s before sample t=0\.2 s exceeds max_gap 0\.02 s"),
    ],
)
def test_bad_sample_is_a_clear_error_and_leaves_the_state(kit, linear, q, t, match):
    est = linear.build(N)
    ramp = np.array([0.1, 0.2, 0.3])
    est.reset(np.zeros(N), 0.0, dq=ramp)
    for k in range(1, 11):
        est.update(ramp * k * kit.PERIOD, k * kit.PERIOD)
    with pytest.raises(EstimationError, match=match):
        est.update(np.array(q, dtype=float), t)
    # The bad sample changed nothing: the ramp goes on being estimated exactly.
    np.testing.assert_allclose(est.update(ramp * 0.011, 0.011), ramp, atol=1e-9)


def test_bad_reset_is_a_clear_error(kit, linear):
    est = linear.build(N)
    with pytest.raises(EstimationError, match=r"dq\[0\] \(joint 1\) at t=0\.0 s is not finite"):
        est.reset(np.zeros(N), 0.0, dq=np.array([math.nan, 0.0, 0.0]))


# --- a stopped joint reads exactly zero ----------------------------------------------------------------
def _with_rest(method: str, rest_tolerance_counts: float = 0.5):
    cfg = load_config().estimation.model_copy(
        update={"method": method, "rest_tolerance_counts": rest_tolerance_counts}
    )
    model = rule_model(load_config()) if method == "observer" else None
    return make_estimator(cfg, N, 1000.0, resolution=2 * math.pi / 98304, model=model), cfg.rest_window_s


METHODS = ["backward", "butterworth", "savgol", "tracking", "levant", "observer"]


@pytest.mark.parametrize("method", METHODS)
def test_stopped_joint_reads_exactly_zero(kit, method):
    """Joint 1 moves then stops; joint 2 never moves; joint 3 keeps moving. Once a count has stayed put
    for rest_window_s the joint reads 0.0 exactly (not quantisation noise); the moving joint is untouched."""
    est, window = _with_rest(method)
    t = np.arange(1500) * kit.PERIOD
    s = np.clip(t / 0.5, 0.0, 1.0)
    q = np.column_stack([0.1 + 0.05 * s**3 * (10 - 15 * s + 6 * s * s), np.full_like(t, 0.2), 0.3 + 0.2 * t])
    qm = kit.quantise(q, 2 * math.pi / 98304, np.random.default_rng(5))
    v = kit.run(est, t, qm)
    last_change = np.flatnonzero(np.diff(qm[:, 0]))[-1] + 1
    settled = t >= t[last_change] + window
    assert settled.any()
    assert np.all(v[settled, 0] == 0.0)
    assert np.all(v[:, 1] == 0.0)  # at rest from activation on
    assert np.all(v[50:, 2] != 0.0)
    if est.acceleration is not None:
        assert est.acceleration[0] == 0.0 and est.acceleration[1] == 0.0


def test_rest_does_not_touch_a_moving_joint(kit):
    """Counting every sample, the rest logic never engages: outputs equal those with it disabled."""
    t = np.arange(600) * kit.PERIOD
    q = kit.quantise((0.3 + 0.2 * t)[:, None] * np.ones(N), 2 * math.pi / 98304, np.random.default_rng(2))
    with_rest, _ = _with_rest("tracking")
    base = load_config().estimation.model_copy(update={"method": "tracking", "rest_window_s": 0.0})
    without = make_estimator(base, N, 1000.0)
    np.testing.assert_array_equal(kit.run(with_rest, t, q), kit.run(without, t, q))


def test_rest_tolerance_absorbs_a_dithering_count(kit):
    """An encoder sitting on an edge toggles between two counts: with a tolerance of 1.5 counts the
    joint is at rest (0.0); with the default 0.5 (same count only) the toggling is motion."""
    res = 2 * math.pi / 98304
    t = np.arange(300) * kit.PERIOD
    q = (0.4 + res * (np.arange(300) % 2))[:, None] * np.ones(N)
    tolerant, window = _with_rest("savgol", rest_tolerance_counts=1.5)
    strict, _ = _with_rest("backward")
    assert np.all(kit.run(tolerant, t, q)[t >= window] == 0.0)
    assert np.all(kit.run(strict, t, q)[1:] != 0.0)


# --- the factory and the config ------------------------------------------------------------------------
def test_factory_builds_the_configured_method_from_the_rig_config():
    cfg = load_config()
    est = make_estimator(cfg)
    assert isinstance(est, ModelObserver) and est.bandwidth_hz == 20.0  # the bench's choice
    assert est.rest_tolerance == pytest.approx(np.full(3, 0.5 * 2 * math.pi / 98304))
    savgol = cfg.model_copy(update={"estimation": cfg.estimation.model_copy(update={"method": "savgol"})})
    assert isinstance(make_estimator(savgol), SavitzkyGolay)  # compiled or Python
    assert make_estimator(savgol).window == 30  # 30 ms at 1 kHz
    slow = savgol.model_copy(update={"timing": cfg.timing.model_copy(update={"rate_hz": 500.0})})
    assert make_estimator(slow).window == 15  # the window keeps its 30 ms
    tracking = cfg.model_copy(update={"estimation": cfg.estimation.model_copy(update={"method": "tracking"})})
    assert isinstance(make_estimator(tracking), TrackingObserver)


def test_factory_names_the_key_of_an_impossible_setting():
    cfg = load_config()
    est = cfg.estimation.model_copy(
        update={
            "method": "butterworth",
            "butterworth": cfg.estimation.butterworth.model_copy(update={"cutoff_hz": 600}),
        }
    )
    with pytest.raises(
        ConfigError, match=r"estimation\.butterworth: butterworth cut-off 600 Hz .* \(0, 500\) Hz"
    ):
        make_estimator(est, N, 1000.0)
    with pytest.raises(TypeError, match="n and rate_hz are required"):
        make_estimator(est)
