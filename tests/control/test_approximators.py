"""The regressors of Sections 7.1.1 and 7.1.2: shapes, layout and the properties the law relies on."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rig.config.control import FuzzyConfig, NeuralConfig
from rig.control.approximators import (
    FuzzyApproximator,
    NeuralApproximator,
    block_diagonal,
    make_approximator,
    shoulder_triangle,
)


def test_neural_features_are_tanh_of_the_weighted_input_plus_each_bias():
    nn = NeuralApproximator(NeuralConfig())
    q1, dq1, qd1, dqd1, ddqd1 = 0.3, -0.2, 0.25, -0.1, 0.05
    s = q1 + dq1 - qd1 - dqd1 - ddqd1  # weights [1 1 -1 -1 -1]
    expected = np.tanh(np.arange(-3.0, 4.0) + s)
    assert nn.n_features == 7
    np.testing.assert_allclose(nn.features(q1, dq1, qd1, dqd1, ddqd1), expected, rtol=0, atol=1e-15)


def test_block_diagonal_regressor_gives_21_parameters_for_three_joints():
    nn = NeuralApproximator(NeuralConfig())
    xi = nn.features(0.1, 0.0, 0.0, 0.0, 0.0).copy()
    big = block_diagonal(xi, 3)
    assert big.shape == (3, 21)
    theta = np.arange(21.0).reshape(3, 7)
    np.testing.assert_allclose(big @ theta.ravel(), theta @ xi)


def test_shoulder_triangle_peaks_and_saturation():
    assert shoulder_triangle(0.0, 1.0) == (0.0, 1.0, 0.0)
    assert shoulder_triangle(-1.0, 1.0) == (1.0, 0.0, 0.0)
    assert shoulder_triangle(5.0, 1.0) == (0.0, 0.0, 1.0)
    assert shoulder_triangle(0.5, 1.0) == (0.0, 0.5, 0.5)


@given(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0))
def test_fuzzy_firing_strengths_are_a_partition_of_unity(r1, r2):
    fs = FuzzyApproximator(FuzzyConfig())
    u1, u2 = r1 * fs.position_universe, r2 * fs.velocity_universe  # inside the universes and beyond
    xi = fs.features(u1, u2, 0.0, 0.0, 0.0).reshape(9, 3)
    w = xi[:, 0]
    assert np.all(w >= 0) and math.isclose(w.sum(), 1.0, rel_tol=1e-12)
    np.testing.assert_allclose(xi[:, 1], w * u1, rtol=1e-12, atol=0)
    np.testing.assert_allclose(xi[:, 2], w * u2, rtol=1e-12, atol=0)


def test_fuzzy_universes_are_the_degrees_of_fig_13_in_radians():
    fs = FuzzyApproximator(FuzzyConfig())
    assert math.isclose(fs.position_universe, math.radians(0.01))
    assert math.isclose(fs.velocity_universe, math.radians(0.2))
    # zero error fires only (zero, zero) = rule 4; an error at +U in both fires only (pos, pos) = rule 8
    w0 = fs.features(1.0, 2.0, 1.0, 2.0, 0.0).reshape(9, 3)[:, 0].copy()
    assert w0.tolist() == [0, 0, 0, 0, 1, 0, 0, 0, 0]
    w8 = fs.features(fs.position_universe, fs.velocity_universe, 0.0, 0.0, 0.0).reshape(9, 3)[:, 0]
    np.testing.assert_allclose(w8, np.eye(9)[8], atol=1e-12)


def test_fuzzy_has_27_features_per_joint_81_in_all():
    fs = FuzzyApproximator(FuzzyConfig())
    assert fs.n_features == 27
    assert block_diagonal(fs.features(0.0, 0.0, 0.0, 0.0, 0.0), 3).shape == (3, 81)


def test_unknown_approximator_is_named():
    with pytest.raises(ValueError, match="unknown approximator 'rbf'"):
        make_approximator("rbf", NeuralConfig(), FuzzyConfig())
