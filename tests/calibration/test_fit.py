"""The least-squares fit on synthetic sensors: exact without noise, within its stated uncertainty with it."""

import numpy as np
import pytest

from rig.calibration.checks import fit_loads, full_scale
from rig.calibration.errors import FitError
from rig.calibration.fit import compare_nominal, fit_calibration, gram_inverse, propagate_std
from rig.calibration.quality import residual_figures
from rig.sensor.equations import nominal_matrix

NOISE = 0.007  # N per channel: the simulated DAQ's sqrt(2) * 0.005 N per cell


def per_sample_loads(plan):
    """The fit design as `analyse` builds it: the tare's and each fit step's load, once per sample."""
    loads, steps = fit_loads(plan)
    reps = [plan.capture.tare_samples] + [plan.capture.samples] * len(steps)
    return np.repeat(loads, reps, axis=0)


def test_noise_free_fit_recovers_the_sensor_exactly(plan, sensor, true_map):
    a, f0 = true_map
    w = per_sample_loads(plan)
    fit = fit_calibration(w, w @ a.T + f0, full_scale(sensor), sensor.cell_range)
    np.testing.assert_allclose(fit.matrix, np.linalg.inv(a), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(fit.bias, -np.linalg.inv(a) @ f0, atol=1e-12)
    assert fit.matrix_std.max() < 1e-9  # no residual, no uncertainty


def test_stated_uncertainty_matches_the_spread_of_repeated_calibrations(plan, sensor, true_map):
    a, f0 = true_map
    fs, w = full_scale(sensor), per_sample_loads(plan)
    c, b = np.linalg.inv(a), -np.linalg.inv(a) @ f0
    predicted_c, predicted_b = propagate_std(c, b, gram_inverse(w, fs), np.full(6, NOISE**2))
    rng = np.random.default_rng(7)
    runs = 300
    fits = [fit_calibration(w, w @ a.T + f0 + rng.normal(0, NOISE, (len(w), 6)), fs, sensor.cell_range)
            for _ in range(runs)]
    spread_c = np.std([f.matrix for f in fits], axis=0, ddof=1)
    spread_b = np.std([f.bias for f in fits], axis=0, ddof=1)
    # A std from 300 draws has a relative standard error of 1/sqrt(2*299) = 4 %; first-order propagation is
    # exact to (noise/signal)^2 ~ 1e-6 here. +-20 % is 5 standard errors for each of the 42 parameters.
    np.testing.assert_array_less(np.abs(spread_c / predicted_c - 1), 0.20)
    np.testing.assert_array_less(np.abs(spread_b / predicted_b - 1), 0.20)
    # each fit estimates its own std from its residuals (s_j has ~8200 dof): within 5 % of the truth
    np.testing.assert_allclose(fits[0].matrix_std, predicted_c, rtol=0.05)
    np.testing.assert_allclose(fits[0].channel_std, NOISE, rtol=0.05)
    # and every fit lies within 5 standard uncertainties of the truth: P(|z| > 5) = 5.7e-7, so over the
    # 300 x 36 elements drawn here a false failure has a chance of 0.6 %
    worst = max(np.max(np.abs(f.matrix - c) / predicted_c) for f in fits)
    assert worst < 5.0


def test_a_dead_channel_is_refused_as_ill_conditioned(plan, sensor, true_map):
    a, f0 = true_map
    a = a.copy()
    a[2] = 0.0  # F3 reads nothing: its INA or a cell's wire is broken
    w = per_sample_loads(plan)
    f = w @ a.T + f0 + np.random.default_rng(0).normal(0, NOISE, (len(w), 6))
    with pytest.raises(FitError, match=r"ill-conditioned: scaled condition number .* a channel barely"):
        fit_calibration(w, f, full_scale(sensor), sensor.cell_range)


def test_a_design_without_loads_is_refused(sensor):
    w = np.zeros((50, 6))
    with pytest.raises(FitError, match="singular"):
        fit_calibration(w, np.random.default_rng(0).normal(0, 1, (50, 6)), full_scale(sensor), 14.7)


def test_nominal_comparison_reads_gain_errors_and_cross_talk(sensor, plan):
    n, fs = nominal_matrix(sensor.d1, sensor.d2), full_scale(sensor)
    w = per_sample_loads(plan)
    # the sensor reads Fx 2 % high and mixes 1 % of Mz into Fx (in N per N·m), through the nominal map
    k = np.eye(6)
    k[0, 0], k[0, 5] = 1.02, 0.01
    a = np.linalg.inv(n) @ k
    fit = fit_calibration(w, w @ a.T, fs, sensor.cell_range)
    cmp = compare_nominal(fit, n, fs, sensor.cell_range)
    assert cmp.gain_error_pct[0] == pytest.approx(2.0)
    np.testing.assert_allclose(cmp.gain_error_pct[1:], 0, atol=1e-9)
    # a full-scale Mz (0.588 N·m) shows 0.00588 N on Fx: 0.0133 % of Fx's 44.1 N
    assert cmp.crosstalk_pct[0, 5] == pytest.approx(0.01 * fs[5] / fs[0] * 100)
    cmp.crosstalk_pct[0, 5] = 0
    np.testing.assert_allclose(cmp.crosstalk_pct, 0, atol=1e-9)


def test_u95_covers_95_percent_of_white_residuals():
    rng = np.random.default_rng(3)
    sigma = np.array([1.0, 2.0, 3.0, 0.01, 0.02, 0.03])
    e = rng.normal(0, sigma, (20000, 6))
    f = residual_figures(e, np.ones(6), 0)
    inside = (np.abs(e) <= f.u95).mean(axis=0)
    # binomial standard error sqrt(0.95 * 0.05 / 20000) = 0.15 %: +-0.6 % is 4 of them
    np.testing.assert_allclose(inside, 0.95, atol=0.006)
    np.testing.assert_allclose(f.rms, sigma, rtol=0.03)
