"""Eq. (13): the rate, both branches of the projection, and the clamp that keeps ||Theta|| <= M_theta."""

import numpy as np
import pytest

from rig.control.adaptation import AdaptiveLaw
from rig.control.approximators import block_diagonal

RNG = np.random.default_rng(7)


def _law(rates=(0.75, 0.75, 0.75), p=7, m_theta=1.0) -> AdaptiveLaw:
    return AdaptiveLaw(rates, p, m_theta)


def test_inside_the_ball_the_rate_is_minus_rho_inverse_xi_transpose_l_x2():
    law = _law(rates=(0.5, 1.0, 2.0))
    xi = RNG.normal(size=7)
    l_x2 = np.array([0.01, -0.02, 0.03])
    big = block_diagonal(xi, 3)
    r_inv = np.repeat([1 / 0.5, 1.0, 1 / 2.0], 7)
    expected = -r_inv * (big.T @ l_x2)
    np.testing.assert_allclose(law.rate(xi, l_x2).ravel(), expected, rtol=1e-14)
    assert not law.projected


def _on_ball(law: AdaptiveLaw, xi: np.ndarray, outward: bool, rates=(0.75, 0.75, 0.75)) -> np.ndarray:
    """Theta on the sphere, aligned so that the unprojected rate points out (or in)."""
    l_x2 = np.array([0.02, -0.01, 0.03])
    g = -(l_x2[:, None] * xi) / np.array(rates)[:, None]
    theta = g + 0.3 * RNG.normal(size=g.shape)
    if (np.vdot(theta, g) > 0) != outward:
        theta = -theta
    law.set_theta(theta / np.linalg.norm(theta) * law.m_theta)
    return l_x2


def test_on_the_ball_heading_out_the_printed_correction_keeps_the_norm():
    law = _law()
    xi = RNG.normal(size=7)
    l_x2 = _on_ball(law, xi, outward=True)
    theta = law.theta.copy()
    rate = law.rate(xi, l_x2).copy()
    assert law.projected
    # eq. (13), branch 2 as printed for equal rho:
    #   -rho^-1 Xi^T L x2 + rho^-1 (x2^T L^T Xi Theta) Theta / ||Theta||^2
    big = block_diagonal(xi, 3)
    s = float(l_x2 @ (big @ theta.ravel()))
    assert s < 0  # the printed branch condition
    printed = -(big.T @ l_x2) / 0.75 + s / 0.75 * theta.ravel() / np.vdot(theta, theta)
    np.testing.assert_allclose(rate.ravel(), printed, rtol=1e-12, atol=1e-15)
    assert abs(np.vdot(theta, rate)) < 1e-14 * np.linalg.norm(rate)


def test_on_the_ball_heading_in_the_rate_is_left_alone():
    law = _law()
    xi = RNG.normal(size=7)
    l_x2 = _on_ball(law, xi, outward=False)
    rate = law.rate(xi, l_x2)
    assert not law.projected
    np.testing.assert_allclose(rate, -(l_x2[:, None] * xi) / 0.75, rtol=1e-14)


def test_unequal_rates_still_move_tangentially_on_the_ball():
    rates = (0.2, 1.0, 5.0)
    law = _law(rates=rates)
    xi = RNG.normal(size=7)
    l_x2 = _on_ball(law, xi, outward=True, rates=rates)
    theta = law.theta.copy()
    rate = law.rate(xi, l_x2)
    assert law.projected
    assert abs(np.vdot(theta, rate)) < 1e-12 * np.linalg.norm(rate)


def test_many_outward_steps_never_leave_the_ball():
    """A constant push outwards for 10 s at 1 kHz with a large dt-rate product: the clamp holds the bound."""
    law = _law(m_theta=0.5)
    xi = np.ones(7)
    l_x2 = np.array([-1.0, 2.0, -3.0])
    norms = []
    for _ in range(10_000):
        law.step(xi, l_x2, 1e-3)
        norms.append(law.norm)
    assert max(norms) <= 0.5 * (1 + 1e-12)
    assert law.projected and abs(norms[-1] - 0.5) < 1e-12  # it reached the bound and stayed on it


def test_bad_parameters_are_refused_with_their_values():
    with pytest.raises(ValueError, match="rho must be > 0"):
        AdaptiveLaw((0.75, 0.0, 0.75), 7, 1.0)
    law = _law()
    with pytest.raises(ValueError, match="exceeds m_theta"):
        law.set_theta(np.ones((3, 7)))


@pytest.mark.parametrize("outward", [True, False])
def test_the_fast_euler_step_is_theta_plus_dt_times_the_rate(outward):
    """step() rearranges rate() for speed; both branches must give the same Euler increment."""
    rates = (0.5, 0.75, 2.0)
    law = _law(rates=rates, m_theta=2.0)
    xi = RNG.normal(size=7)
    l_x2 = _on_ball(law, xi, outward=outward, rates=rates)
    theta = law.theta.copy()
    expected = theta + 1e-3 * law.rate(xi, l_x2)
    branch = law.projected
    law.step(xi, l_x2, 1e-3)
    assert law.projected == branch == outward
    expected *= min(1.0, 2.0 / np.linalg.norm(expected))  # the clamp
    np.testing.assert_allclose(law.theta, expected, rtol=1e-12, atol=1e-15)
    assert abs(law.norm - np.linalg.norm(law.theta)) < 1e-12
