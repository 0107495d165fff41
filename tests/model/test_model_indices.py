"""Section 7.2's indices on signals whose integrals are known in closed form."""

import math

import numpy as np
import pytest

from rig.loading import load_config
from rig.model.constraint import LineConstraint
from rig.model.indices import performance_indices
from rig.model.reference import JointReference

T = np.linspace(0.0, 4.0, 4001)  # 1 kHz over 4 s, like a run


def test_constant_error_gives_its_norm_and_sums_the_areas():
    q = np.zeros((T.size, 3))
    qd = q + np.array([0.003, -0.004, 0.0])  # ‖x̃‖ = 5 mrad throughout
    tau = np.column_stack([np.full(T.size, 0.1), np.full(T.size, -0.2), np.zeros(T.size)])
    lam = np.column_stack([np.sin(2 * np.pi * T), np.full(T.size, 0.01)])  # ∫|sin 2πt| over 4 s = 8/π
    out = performance_indices(T, q, qd, tau, lam)
    assert out["L2_rad"] == pytest.approx(0.005, rel=1e-12)
    assert out["E_tau_Nms"] == pytest.approx(0.3 * 4.0, rel=1e-12)
    # trapezoid at 1 kHz on a 1 Hz sine (kinks at its zeros fall on samples): (2πh)²/12 ≈ 3e-6 relative
    assert out["E_lambda_1"] == pytest.approx(8 / math.pi, rel=1e-5)
    assert out["E_lambda_2"] == pytest.approx(0.04, rel=1e-12)
    assert out["E_lambda"] == pytest.approx(out["E_lambda_1"] + out["E_lambda_2"], rel=1e-15)


def test_l2_is_an_rms_over_time_not_a_sum():
    q = np.zeros((T.size, 1))
    qd = np.sin(np.pi * T)[:, None] * 0.01  # RMS of 0.01 sin over whole half-periods: 0.01/√2
    out = performance_indices(T, q, qd, np.zeros(T.size), np.zeros((T.size, 2)))
    assert out["L2_rad"] == pytest.approx(0.01 / math.sqrt(2), rel=1e-6)


def test_cartesian_figure_in_metres():
    cfg = load_config()
    con = LineConstraint.from_config(cfg)
    ref = JointReference.from_config(cfg, con)
    qd = np.array([ref(t)[0] for t in T[::10]])
    q = np.array([con.full(row[0] + 1e-3) for row in qd])  # 1 mrad ahead in q1, on the rule
    out = performance_indices(T[::10], q, qd, np.zeros((q.shape[0], 3)), np.zeros((q.shape[0], 2)), con)
    # the tip moves along the rule by ‖∂(x,y)/∂q · L‖ ≈ 0.2-0.4 m/rad: a 1 mrad lead is a few tenths of a mm
    assert 1e-4 < out["L2_cartesian_m"] < 5e-4
    assert out["L2_rad"] > 1e-3  # q2, q3 move with q1 through σ


def test_bad_samples_are_named():
    z = np.zeros((T.size, 3))
    with pytest.raises(ValueError, match="tau must have one row per sample"):
        performance_indices(T, z, z, np.zeros((5, 3)), np.zeros(T.size))
    with pytest.raises(ValueError, match="t must increase strictly"):
        performance_indices(np.array([0.0, 0.0]), np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2))
    q = np.zeros((T.size, 3))
    q[7, 1] = np.nan
    with pytest.raises(ValueError, match="q has non-finite entries .first at sample 7"):
        performance_indices(T, q, np.zeros((T.size, 3)), np.zeros((T.size, 3)), np.zeros(T.size))
