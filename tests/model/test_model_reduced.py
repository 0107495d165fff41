"""Eq. (6): the generic matrices, the float fast path, and the properties the paper states.

Ȧ_L is a 5-point finite difference in time (h = 1e-4 s, along q1 = q1₀ + q̇1 t): truncation ≈ h⁴/30·|A_L⁽⁵⁾|
with A_L and its derivatives O(1) in SI units here, rounding ≈ ε/h ≈ 2e-12; tolerance 1e-9.
The fast path evaluates the same closed form in another arrangement: agreement to 1e-13 (rounding).
"""

import numpy as np
import pytest

from rig.loading import load_config
from rig.model.constraint import LineConstraint
from rig.model.dynamics import PlanarArm
from rig.model.reduced import reduced_terms
from rig.model.reference import JointReference
from rig.model.rule import RuleDynamics


def _stencil(f, h=1e-4):
    return (f(-2 * h) - 8 * f(-h) + 8 * f(h) - f(2 * h)) / (12 * h)


@pytest.fixture(scope="module")
def setup():
    cfg = load_config()
    con = LineConstraint.from_config(cfg)
    a = PlanarArm.from_config(cfg, true_plant=True)
    arm = PlanarArm(a.masses, a.inertias, a.lengths, a.coms, (0.0, -9.81))  # gravity on, to test LᵀG
    ref = JointReference.from_config(cfg, con)
    lo, hi = sorted((ref.q1_start, ref.q1_end))
    return arm, con, np.linspace(lo, hi, 15)


def _terms(arm, con, q1, dq1):
    q = con.full(q1)
    return reduced_terms(arm, con, q, con.L(q)[:, 0] * dq1)


def test_shapes_and_a_l_positive(setup):
    arm, con, grid = setup
    t = _terms(arm, con, grid[0], 0.3)
    assert t.L.shape == t.L_dot.shape == t.ML.shape == t.C_L.shape == (3, 1)
    assert t.A_L.shape == t.LtC_L.shape == (1, 1) and t.LtG.shape == (1,)
    assert all(_terms(arm, con, q1, 0.0).A_L[0, 0] > 0 for q1 in grid)


def test_a_l_dot_minus_2_lt_c_l_vanishes(setup):
    arm, con, grid = setup
    for q1 in grid:
        for dq1 in (-0.7, 0.25):
            t = _terms(arm, con, q1, dq1)
            a_dot = _stencil(lambda h, q1=q1, dq1=dq1: _terms(arm, con, q1 + dq1 * h, dq1).A_L[0, 0])
            assert a_dot - 2.0 * t.LtC_L[0, 0] == pytest.approx(0.0, abs=1e-9)


def test_reduced_equation_is_lt_times_the_full_one(setup):
    # q̈ = L q̈1 + L̇ q̇1 on the constraint: Lᵀ(Mq̈ + Cq̇ + G) = A_L q̈1 + LᵀC_L q̇1 + LᵀG
    arm, con, grid = setup
    for q1 in grid[::3]:
        dq1, ddq1 = 0.4, -1.3
        t = _terms(arm, con, q1, dq1)
        q = con.full(q1)
        dq = t.L[:, 0] * dq1
        ddq = t.L[:, 0] * ddq1 + t.L_dot[:, 0] * dq1
        full = t.L[:, 0] @ arm.inverse_dynamics(q, dq, ddq)
        reduced = t.A_L[0, 0] * ddq1 + t.LtC_L[0, 0] * dq1 + t.LtG[0]
        assert full == pytest.approx(reduced, abs=1e-13)


def test_scalar_fast_path_matches_the_matrices(setup):
    arm, con, grid = setup
    fast = RuleDynamics(arm, con)
    for q1 in grid:
        dq1 = 0.6
        t = _terms(arm, con, q1, dq1)
        a, h, g, d1, d2, ct, st, *_ = fast.terms(q1)
        theta, d1_ref, d2_ref = con.link2_angle(q1)
        assert (d1, d2) == pytest.approx((d1_ref, d2_ref), abs=1e-13)
        assert (ct, st) == pytest.approx((np.cos(theta), np.sin(theta)), abs=1e-15)
        assert a == pytest.approx(t.A_L[0, 0], abs=1e-13)
        assert h * dq1 * dq1 == pytest.approx(t.LtC_L[0, 0] * dq1, abs=1e-13)
        assert g == pytest.approx(t.LtG[0], abs=1e-12)


def test_scalar_multipliers_solve_the_full_equation(setup):
    # λ from rows 2, 3 against the least-squares solution of Jcᵀλ = Mq̈ + Cq̇ + G − τ over all three rows,
    # at a q̈1 that satisfies eq. (6) for an arbitrary τ; rounding of terms O(10 N·m) gives ~1e-14
    arm, con, grid = setup
    fast = RuleDynamics(arm, con)
    tau = np.array([0.3, -0.2, 0.15])
    for q1 in grid[::2]:
        dq1 = -0.45
        t = _terms(arm, con, q1, dq1)
        ddq1 = (t.L[:, 0] @ tau - t.LtC_L[0, 0] * dq1 - t.LtG[0]) / t.A_L[0, 0]
        q = con.full(q1)
        dq = t.L[:, 0] * dq1
        ddq = t.L[:, 0] * ddq1 + t.L_dot[:, 0] * dq1
        resid = arm.inverse_dynamics(q, dq, ddq) - tau
        lam_ref, *_ = np.linalg.lstsq(con.jacobian(q).T, resid, rcond=None)
        np.testing.assert_allclose(con.jacobian(q).T @ lam_ref, resid, atol=1e-12)  # consistent
        lam = fast.multipliers(fast.terms(q1), dq1, ddq1, tuple(tau))
        np.testing.assert_allclose(lam, lam_ref, atol=1e-11)
