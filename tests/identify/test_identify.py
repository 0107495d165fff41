"""Identification on records whose truth is known: noise-free (exact), noisy (the covariance), refusals."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.stats import chi2

from rig.identify.pipeline import Options, identify_recordings
from rig.identify.recording import IdentifyError, check
from rig.loading import load_config

from .synthetic import recording, true_parameters


@pytest.fixture(scope="module")
def cfg():
    return load_config()


def test_a_noise_free_record_gives_the_base_parameters_to_1e_6(cfg):
    """q sampled exactly from a band-limited excitation: the spectral derivatives are exact to rounding, so
    is τ = Y π, and least squares returns π to rounding times the condition number (measured ~1e-12)."""
    result = identify_recordings([recording(cfg, periods=3)], Options(skip_periods=0))
    _, base, truth = true_parameters(cfg)
    assert result.fit.names == base.names
    assert np.abs(result.fit.estimate - truth).max() <= 1e-6 * np.abs(truth).max()
    assert np.all(np.abs(result.fit.estimate - truth) <= 1e-6 * np.abs(truth))  # each, relative
    # the true arm is physical, so consistency keeps the estimate (to rounding) and picks an arm of it
    assert not result.consistent.projected
    # noise-free, σ is rounding too, so `moved` (in σ) says nothing here: compare the values instead
    assert np.allclose(result.consistent.parameters, result.fit.estimate, rtol=1e-9, atol=0)
    arm = result.consistent.arm.arm(base.lengths, base.gravity)
    assert np.allclose(base.parameters(arm)[: base.n_inertial], truth[: base.n_inertial], rtol=1e-9, atol=0)


def test_a_record_without_its_excitation_is_filtered_and_still_gives_the_parameters(cfg):
    """Any run (no excitation.yaml): zero-phase Butterworth, central differences, ends trimmed. Not exact:
    the central differences err by ~(ω dt)²/6 and the filter's passband is not flat; measured 2e-4 at
    15 Hz, so 1e-3 relative."""
    rec = dataclasses.replace(recording(cfg, periods=3), excitation=None)
    result = identify_recordings([rec], Options(filter_cutoff_hz=15.0))
    _, _, truth = true_parameters(cfg)
    assert np.all(np.abs(result.fit.estimate - truth) <= 1e-3 * np.abs(truth))


def test_torque_constant_ratios_are_identified_relative_to_joint_1(cfg):
    gains = np.array([1.05, 0.97, 1.04])  # the default plant's torque-constant errors
    result = identify_recordings([recording(cfg, gains=gains)], Options(skip_periods=0, ratios=True))
    _, _, truth = true_parameters(cfg)
    scaled = truth / gains[0]  # the common scale stays unknown: π in joint 1's torque units
    assert np.all(np.abs(result.fit.estimate[: truth.size] - scaled) <= 1e-6 * np.abs(scaled))
    assert np.allclose(result.gains, gains / gains[0], rtol=1e-9, atol=0)


def test_the_covariance_matches_the_scatter_over_seeds(cfg):
    """White noise on τ (a different level per joint, so the weights matter), 40 seeds.

    The sample variance over 40 seeds is σ² χ²(39)/39: the ratio of the scatter to the covariance's
    standard deviation lies within √(χ²₀.₀₀₁(39)/39) = 0.68 and √(χ²₀.₉₉₉(39)/39) = 1.33 for each of the
    11 parameters unless the covariance is wrong (a 2 % chance for the family at these fixed seeds).
    """
    noise = (0.004, 0.002, 0.001)
    seeds = 40
    # 20 Hz: 120 harmonics of the 6 s period, 241 independent values a joint, so each σ_i is estimated to
    # 1/√(2·241) = 4.6 % (one standard deviation): rtol 0.15 below is over 3 of them
    options = Options(skip_periods=0, harmonic_cutoff_hz=20.0)
    estimates, stds = [], []
    for seed in range(seeds):
        result = identify_recordings([recording(cfg, periods=2, noise_std=noise, seed=seed)], options)
        estimates.append(result.fit.estimate)
        stds.append(result.fit.std)
        assert np.allclose(result.fit.sigma, np.array(noise) / np.sqrt(2), rtol=0.15)  # 2 periods averaged
    scatter = np.std(estimates, axis=0, ddof=1)
    predicted = np.mean(stds, axis=0)
    low, high = (np.sqrt(chi2.ppf(p, seeds - 1) / (seeds - 1)) for p in (0.001, 0.999))
    ratio = scatter / predicted
    assert np.all((low < ratio) & (ratio < high)), dict(zip(result.fit.names, ratio.round(3), strict=True))
    _, _, truth = true_parameters(cfg)
    bias = (np.mean(estimates, axis=0) - truth) / (predicted / np.sqrt(seeds))  # unbiased: within ~3.3 σ/√N
    assert np.all(np.abs(bias) < 4.0)


def test_bad_recordings_are_refused_with_the_reason(cfg):
    good = recording(cfg, periods=3)
    short = dataclasses.replace(good, t=good.t[:1500], q=good.q[:1500], tau=good.tau[:1500])
    with pytest.raises(IdentifyError, match=r"too short: 1\.499 s of controlled motion, at least 2 s"):
        check(short)
    still = good.q.copy()
    still[:, 1] = still[0, 1]
    with pytest.raises(IdentifyError, match=r"joint2 never moved"):
        check(dataclasses.replace(good, q=still))
    clamped = good.tau.copy()
    limit = cfg.safety.torque_limits[2]
    clamped[3000:3010, 2] = limit
    with pytest.raises(IdentifyError, match=r"joint3's command is saturated at 1 N·m from t = 3\.000 s"):
        check(dataclasses.replace(good, tau=clamped))
    check(good)  # and the good one passes
