"""λ <-> sensor wrench: the map must be the physics of f = Jcᵀλ, not just invertible."""

import math

import numpy as np
import pytest

from rig.loading import load_config
from rig.model.constraint import LineConstraint
from rig.model.contact import multipliers_to_wrench, wrench_to_multipliers


@pytest.fixture(scope="module")
def con():
    return LineConstraint.from_config(load_config())


def test_alpha_90_gives_the_normal_force_on_x(con):
    w = multipliers_to_wrench(np.array([0.2, -0.03]), con)
    assert w[0] == pytest.approx(-math.sqrt(1 + con.beta**2) * 0.2, rel=1e-14)
    assert w[1] == pytest.approx(0.0, abs=1e-15)
    assert w[5] == -0.03 and not w[2:5].any()


def test_round_trip(con):
    lam = np.array([-0.7, 0.11])
    np.testing.assert_allclose(wrench_to_multipliers(multipliers_to_wrench(lam, con), con), lam, rtol=1e-14)


def test_wrench_reproduces_jc_transpose_lambda(con):
    # the tip force (sensor frame rotated by c to the base) and Mz, through the tip's Jacobian, are Jcᵀλ
    q = con.full(0.3)
    lam = np.array([0.5, -0.02])
    w = multipliers_to_wrench(lam, con)
    c = con.c
    f_base = np.array([[math.cos(c), -math.sin(c)], [math.sin(c), math.cos(c)]]) @ w[:2]
    h = 1e-6
    jac = np.column_stack([
        (np.array(con.end_effector(q + h * e)) - np.array(con.end_effector(q - h * e))) / (2 * h)
        for e in np.eye(3)
    ])  # rows x, y, orientation; central difference, error ≈ h²·0.7 m ≈ 1e-12
    np.testing.assert_allclose(jac.T @ np.array([*f_base, w[5]]), con.jacobian(q).T @ lam, atol=1e-9)


def test_other_alpha_keeps_the_physics():
    cfg = load_config()
    base = LineConstraint.from_config(cfg)
    con = LineConstraint(tuple(base.lengths), base.beta, base.b, math.radians(80.0), branch=base.branch)
    lam = np.array([0.4, 0.01])
    w = multipliers_to_wrench(lam, con)
    assert math.hypot(w[0], w[1]) == pytest.approx(math.sqrt(1 + con.beta**2) * 0.4, rel=1e-14)
    np.testing.assert_allclose(wrench_to_multipliers(w, con), lam, rtol=1e-14)
