"""The rule of Section 7.1: φ, the sign-corrected Jc, σ and L, and the paper's own numbers.

Finite differences use the 5-point stencil with h = 1e-4 rad: φ, Jc, σ, L are trigonometric with
q1-derivatives up to σ⁽⁵⁾ of order 1e2 inside the reference range (cos u stays above 0.5 there), so the
truncation is ≈ h⁴/30·1e2 ≈ 3e-15 and rounding ε/h ≈ 2e-12: 1e-9 leaves a wide margin and still catches
any wrong term (those are O(0.1) or larger).
"""

import math

import numpy as np
import pytest

from rig.loading import load_config
from rig.model.constraint import ConstraintError, LineConstraint
from rig.model.reference import JointReference

H = 1e-4
TOL = 1e-9


def _stencil(f, h=H):
    return (f(-2 * h) - 8 * f(-h) + 8 * f(h) - f(2 * h)) / (12 * h)


@pytest.fixture(scope="module")
def cfg():
    return load_config()


@pytest.fixture(scope="module")
def con(cfg):
    return LineConstraint.from_config(cfg)


@pytest.fixture(scope="module")
def q1_grid(cfg, con):
    ref = JointReference.from_config(cfg, con)
    lo, hi = sorted((ref.q1_start, ref.q1_end))
    return np.linspace(lo - 0.1, hi + 0.1, 25)


def test_defaults_reproduce_the_paper(con):
    # beta, b from the end points; c = pi + atan(beta) - alpha is the printed 15.6 deg
    assert con.beta == pytest.approx(-0.25 / 0.07)
    assert con.b == pytest.approx(0.38 + 0.46 * 0.25 / 0.07)
    assert math.degrees(con.c) == pytest.approx(15.6, abs=0.05)


def test_end_points_match_figure_12(cfg, con):
    # Fig. 12 read off at 0.1 deg: q from about (37.7, 32.7, -54.7) to (-28.8, 82.2, -37.8) deg
    for point, expected in (
        (cfg.task.trajectory.start, (37.7, 32.7, -54.7)),
        (cfg.task.trajectory.end, (-28.8, 82.2, -37.8)),
    ):
        q = con.inverse_kinematics(*point, "positive")
        np.testing.assert_allclose(np.degrees(q), expected, atol=0.1)
        np.testing.assert_allclose(con.full(q[0]), q, atol=1e-12)
        x, y, phi = con.end_effector(q)
        assert (x, y, phi) == pytest.approx((*point, con.c), abs=1e-12)


def test_sigma_lies_on_the_constraint(con, q1_grid):
    for q1 in q1_grid:
        np.testing.assert_allclose(con.phi(con.full(q1)), 0.0, atol=1e-12)


def test_jacobian_is_the_true_derivative_of_phi(con, q1_grid):
    rng = np.random.default_rng(3)
    for q1 in q1_grid[::4]:
        q = con.full(q1) + rng.normal(0, 0.2, 3)  # on and off the constraint alike
        fd = np.column_stack([_stencil(lambda h, i=i, q=q: con.phi(q + h * np.eye(3)[i])) for i in range(3)])
        np.testing.assert_allclose(con.jacobian(q), fd, atol=TOL)


def test_row_1_is_minus_the_printed_one(con):
    q = np.array([0.6, 0.5, -0.9])
    l1, l2, l3, beta = con.l1, con.l2, con.l3, con.beta
    c1, c12, c123 = np.cos(q[0]), np.cos(q[0] + q[1]), np.cos(q.sum())
    s1, s12, s123 = np.sin(q[0]), np.sin(q[0] + q[1]), np.sin(q.sum())
    printed = [
        l1 * c1 + l2 * c12 + l3 * c123 + beta * (l1 * s1 + l2 * s12 + l3 * s123),
        l2 * c12 + l3 * c123 + beta * (l2 * s12 + l3 * s123),
        l3 * c123 + beta * l3 * s123,
    ]
    np.testing.assert_allclose(con.jacobian(q)[0], -np.array(printed), rtol=1e-14)
    np.testing.assert_array_equal(con.jacobian(q)[1], [1.0, 1.0, 1.0])


def test_jacobian_dot_is_its_time_derivative(con):
    q, dq = np.array([0.6, 0.5, -0.9]), np.array([0.3, -0.7, 0.2])
    fd = _stencil(lambda h: con.jacobian(q + h * dq))
    np.testing.assert_allclose(con.jacobian_dot(q, dq), fd, atol=TOL)


def test_L_spans_the_null_space_of_jc_and_is_dsigma(con, q1_grid):
    for q1 in q1_grid:
        q = con.full(q1)
        L = con.L(q)
        assert L.shape == (3, 1) and L[0, 0] == 1.0
        np.testing.assert_allclose(con.jacobian(q) @ L, 0.0, atol=1e-12)
        fd = _stencil(lambda h, q1=q1: con.sigma(q1 + h))
        np.testing.assert_allclose(L[1:, 0], fd, atol=TOL)


def test_L_dot_is_the_derivative_of_L_along_a_motion(con, q1_grid):
    dq1 = -0.4
    for q1 in q1_grid[::3]:
        q = con.full(q1)
        dq = con.L(q)[:, 0] * dq1
        fd = _stencil(lambda h, q1=q1: con.L(con.full(q1 + dq1 * h)))
        np.testing.assert_allclose(con.L_dot(q, dq), fd, atol=TOL)


def test_elbow_alone_does_not_name_the_branch(cfg, con):
    # why the branch is fixed at the start point: at the end point the other branch also has q2 > 0
    q_end = con.inverse_kinematics(*cfg.task.trajectory.end, "positive")
    other = LineConstraint(tuple(con.lengths), con.beta, con.b, con.alpha, branch=-con.branch)
    assert other.full(q_end[0])[1] > 0.0
    assert abs(other.full(q_end[0])[1] - q_end[1]) > 1.0


def test_out_of_reach_q1_is_a_clear_error(con):
    with pytest.raises(ConstraintError, match="outside the rule's reach"):
        con.full(math.pi)


def test_distance_is_perpendicular(con):
    x, y = 0.5, con.beta * 0.5 + con.b
    normal = np.array([con.beta, -1.0]) / math.hypot(con.beta, 1.0)
    assert con.distance(*(np.array([x, y]) + 0.003 * normal)) == pytest.approx(0.003, abs=1e-15)


def test_tips_over_columns_have_end_effectors_bits(con):
    rng = np.random.default_rng(4)
    q = np.vstack([rng.uniform(-4, 4, size=(2000, 3)), [[0.0, -0.0, math.pi], [1e-300, 2.5, -1e9]]])
    tips = con.tips_xy(q)
    one_by_one = np.array([con.end_effector(row)[:2] for row in q])
    assert tips.shape == (len(q), 2)
    assert tips.tobytes() == one_by_one.tobytes()  # the metrics' L2_cartesian_m keeps its last bit
