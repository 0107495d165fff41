"""The model-based observer: its pieces, and every estimator on bench/velocity.py's family of rig motions.

The family (bench/velocity.py) is made here on a 4 kHz truth grid instead of the bench's 10 kHz: the
samples' true velocities are the plant's state at the sample instants either way, only the plant's RK4
step (250 µs, error ~1e-9 rad) and the jitter's granularity (±T/4 = ±1 fine step) differ.
"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from rig.config import ConfigError
from rig.estimation import ModelObserver, RuleModel, make_estimator
from rig.estimation.factory import rule_model
from rig.loading import load_config
from rig.model.constraint import LineConstraint
from rig.model.dynamics import PlanarArm
from rig.model.rule import RuleDynamics

RATE = 1000.0
FINE_HZ = 4000
RES = 2.0 * math.pi / 98304  # the default encoder


def _bench():
    path = Path(__file__).resolve().parents[2] / "bench" / "velocity.py"
    spec = importlib.util.spec_from_file_location("bench_velocity", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["bench_velocity"] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def bench():
    return _bench()


@pytest.fixture(scope="module")
def cfg():
    return load_config()


@pytest.fixture(scope="module")
def motions(bench, cfg):
    return bench.family(cfg, RATE, fine_hz=FINE_HZ)


# --- the pieces -----------------------------------------------------------------------------------------
def test_rule_model_is_eq6_with_its_expansion(cfg):
    """q̈ from the model satisfies A_L q̈1 + h q̇1² + LᵀG = Lᵀτ and lies on the rule: q̈ = L q̈1 + L̇ q̇1."""
    dyn = RuleDynamics(PlanarArm.from_config(cfg), LineConstraint.from_config(cfg))
    model = RuleModel(dyn)
    q1, dq1, tau = 0.3, -0.4, (0.05, -0.02, 0.01)
    ddq = model([q1, 0.0, 0.0], [dq1, 0.0, 0.0], tau)
    tr = dyn.terms(q1)
    lt = tau[0] + (tr.d1 - 1.0) * tau[1] - tr.d1 * tau[2]
    # float rounding only: terms of order 1 rad/s², a handful of operations
    assert tr.a_l * ddq[0] + tr.h * dq1 * dq1 + tr.ltg == pytest.approx(lt, abs=1e-12)
    r = tr.d2 * dq1 * dq1
    assert ddq[1] == pytest.approx((tr.d1 - 1.0) * ddq[0] + r, abs=1e-12)
    assert ddq[2] == pytest.approx(-tr.d1 * ddq[0] - r, abs=1e-12)


def test_disturbance_state_learns_an_unmodelled_constant_acceleration():
    """With a model that misses a constant a0, d converges to a0 and the velocity to the truth (exact
    samples): the type-3 loop has no steady-state error for a constant acceleration."""
    a0, T = 0.8, 1e-3
    model = lambda q, dq, tau: [0.0]  # noqa: E731  (a model that knows nothing)
    est = ModelObserver(1, T, 20.0, model)
    est.reset(np.zeros(1), 0.0)
    for k in range(1, 1001):
        t = k * T
        v = est.update(np.array([0.5 * a0 * t * t]), t, np.zeros(1))
    # after 1 s = 126 time constants of the 20 Hz poles, the transient is gone (rounding: 1e-9)
    assert est.acceleration[0] == pytest.approx(a0, abs=1e-9)
    assert v[0] == pytest.approx(a0 * 1.0, abs=1e-9)


def test_known_torque_gives_no_lag_where_the_model_free_loop_lags(cfg):
    """A torque step the model knows: the observer's velocity error stays at rounding level; without the
    torque (tau=None) the same loop has to learn the step and lags it."""
    dyn = RuleDynamics(PlanarArm.from_config(cfg), LineConstraint.from_config(cfg))
    model = RuleModel(dyn)
    T = 1e-3
    q1, dq1 = 0.3, 0.0
    tau = (0.2, 0.0, 0.0)
    with_tau = ModelObserver(3, T, 20.0, model)
    without = ModelObserver(3, T, 20.0, model)
    q0 = np.array(dyn.point(dyn.terms(q1), q1, 0.0, 0.0).q)
    with_tau.reset(q0, 0.0)
    without.reset(q0, 0.0)
    worst = [0.0, 0.0]
    for k in range(1, 101):  # integrate the model itself finely: the truth the observer should reproduce
        for _ in range(20):
            h = T / 20
            ddq1 = dyn.acceleration(q1, dq1, tau)[1]
            q1, dq1 = q1 + dq1 * h + 0.5 * ddq1 * h * h, dq1 + ddq1 * h
        point = dyn.point(dyn.terms(q1), q1, dq1, 0.0)
        v1 = with_tau.update(np.array(point.q), k * T, np.array(tau))
        v2 = without.update(np.array(point.q), k * T, None)
        worst[0] = max(worst[0], float(np.abs(v1 - point.dq).max()))
        worst[1] = max(worst[1], float(np.abs(v2 - point.dq).max()))
    # with the torque: only the model's one-step prediction error (q̈ varies within the period with q̇):
    # |q̈'| T² ~ 1e-4 rad/s at most; without it, the velocity lags by ~ q̈ / (2π 20 Hz) ~ 1e-2 rad/s
    assert worst[0] < 1e-3 < worst[1]


def test_factory_builds_the_observer_with_the_rigs_nominal_model(cfg):
    obs = cfg.model_copy(update={"estimation": cfg.estimation.model_copy(update={"method": "observer"})})
    est = make_estimator(obs)
    assert isinstance(est, ModelObserver) and isinstance(est.model, RuleModel)
    assert est.model.dynamics.arm.masses.tolist() == [lk.mass for lk in cfg.arm.links]  # nominal, not true
    with pytest.raises(ConfigError, match=r"estimation\.observer: the observer needs the rig's model"):
        make_estimator(obs.estimation, 3, RATE)
    bad = obs.estimation.model_copy(update={"observer": obs.estimation.observer.model_copy(
        update={"bandwidth_hz": 600.0})})
    with pytest.raises(ConfigError, match=r"estimation\.observer: observer bandwidth 600 Hz must lie below"):
        make_estimator(bad, 3, RATE, model=rule_model(cfg))


def test_tau_of_the_wrong_shape_is_a_clear_error(cfg):
    est = make_estimator(cfg.model_copy(update={"estimation": cfg.estimation.model_copy(
        update={"method": "observer"})}))
    est.reset(np.zeros(3), 0.0)
    with pytest.raises(Exception, match=r"tau at t=0.001 s has shape \(2,\), expected \(3,\)"):
        est.update(np.zeros(3), 1e-3, np.zeros(2))


# --- the family ------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def backward_rms(bench, cfg, motions):
    backward = bench.Candidate("backward", cfg.estimation.model_copy(update={"method": "backward"}))
    return {m.name: bench.score(backward, cfg, m, RES, with_lag=False).rms for m in motions}


def _ratios(bench, cfg, motions, backward_rms, candidate):
    return {m.name: bench.score(candidate, cfg, m, RES, with_lag=False).rms / backward_rms[m.name]
            for m in motions}


# Each estimator's bound on RMS / backward difference over the whole family (default encoder, 1 kHz):
# the goal of docs/estimation.md for the observer (0.2, and 0.07 on Section 7); for the others their own
# worst row of the bench (docs/estimation.md's table) with 25 % margin for the test's coarser truth grid.
FAMILY_BOUNDS = {
    "observer": (0.2, 0.07),
    "savgol": (0.25, 0.08),
    "tracking": (0.25, 0.10),
    "butterworth": (0.47, 0.33),
}


@pytest.mark.parametrize("method", list(FAMILY_BOUNDS))
def test_each_estimator_within_its_family_bound(bench, cfg, motions, backward_rms, method):
    c = cfg.estimation.model_copy(update={"method": method})
    ratios = _ratios(bench, cfg, motions, backward_rms, bench.Candidate(method, c))
    worst, section7 = FAMILY_BOUNDS[method]
    assert max(ratios.values()) <= worst, ratios
    assert ratios["section7"] <= section7, ratios


@pytest.mark.parametrize("factor", [0.8, 1.2])
def test_observer_with_a_wrong_model_stays_within_the_bound(bench, cfg, motions, backward_rms, factor):
    """Every link's mass and inertia ±20 % in the observer's model (the plant is already +10–20 % off
    the nominal one): the disturbance state absorbs the difference; still <= 0.2 on every motion."""
    c = cfg.estimation.model_copy(update={"method": "observer"})
    wrong = bench.Candidate("wrong", c, bench.scaled_model(cfg, factor))
    ratios = _ratios(bench, cfg, motions, backward_rms, wrong)
    assert max(ratios.values()) <= 0.2, ratios


def test_default_observer_has_no_lag(bench, cfg, motions):
    """The goal's lag bound, |lag| <= 2 ms, on the motions that move fastest in velocity."""
    c = bench.Candidate("observer", cfg.estimation.model_copy(update={"method": "observer"}))
    for m in motions:
        if m.name in ("ripple-5Hz", "chirp", "accel-steps", "section7"):
            assert abs(bench.score(c, cfg, m, RES).lag) <= 2e-3, m.name
