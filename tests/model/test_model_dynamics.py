"""M, C, G against Lagrange's equations built independently from the kinetic and potential energy.

The reference: centre-of-mass positions by an explicit loop over the links; their velocities by the
complex step (exact to rounding); T = Σ ½m|v|² + ½Iω², quadratic in q̇, so M_ij follows exactly by
polarisation; Ṁq̇, ∂T/∂q and ∂V/∂q by a 5-point central stencil with h = 1e-3. Stencil truncation is
h⁴/30·|f⁽⁵⁾|: the energies are trigonometric in angle sums with rates ≤ 3 rad/s here, so |f⁽⁵⁾| ≲ 3⁵·|f|,
about 1e-10 for |f| ≲ 10 (gravity on); rounding is ≈ ε|f|/h ≈ 2e-12. Hence 1e-9, with 10x margin or more.
"""

import numpy as np
import pytest

from rig.loading import load_config
from rig.model.dynamics import PlanarArm

GRAVITY = (0.0, -9.81)  # a vertical plane, so that G is exercised too
H = 1e-3
TOL = 1e-9


def _stencil(f, h=H):
    return (f(-2 * h) - 8 * f(-h) + 8 * f(h) - f(2 * h)) / (12 * h)


class Lagrange:
    """The arm as energies only, written without the closed form under test."""

    def __init__(self, arm: PlanarArm) -> None:
        self.arm = arm

    def com_positions(self, q):
        pts, joint, angle = [], np.zeros(2, dtype=q.dtype), 0.0
        for i in range(self.arm.n):
            angle = angle + q[i]
            e = np.array([np.cos(angle), np.sin(angle)])
            pts.append(joint + self.arm.coms[i] * e)
            joint = joint + self.arm.lengths[i] * e
        return pts

    def kinetic(self, q, dq):
        eps = 1e-30
        moved = self.com_positions(q.astype(complex) + 1j * eps * dq)
        t = 0.0
        for i, p in enumerate(moved):
            v = p.imag / eps
            omega = np.sum(dq[: i + 1])
            t += 0.5 * self.arm.masses[i] * v @ v + 0.5 * self.arm.inertias[i] * omega**2
        return t

    def potential(self, q):
        g = self.arm.gravity
        return -sum(m * g @ p for m, p in zip(self.arm.masses, self.com_positions(q), strict=True))

    def mass_matrix(self, q):
        n = self.arm.n
        e = np.eye(n)
        m = np.empty((n, n))
        for i in range(n):
            for j in range(n):
                m[i, j] = self.kinetic(q, e[i] + e[j]) - self.kinetic(q, e[i]) - self.kinetic(q, e[j])
        return m

    def bias(self, q, dq):
        """C q̇ + G = Ṁ q̇ − ∂T/∂q + ∂V/∂q (Lagrange's equations minus the M q̈ term)."""
        n = self.arm.n
        m_dot = _stencil(lambda h: self.mass_matrix(q + h * dq))
        e = np.eye(n)
        d_t = np.array([_stencil(lambda h, i=i: self.kinetic(q + h * e[i], dq)) for i in range(n)])
        d_v = np.array([_stencil(lambda h, i=i: self.potential(q + h * e[i])) for i in range(n)])
        return m_dot @ dq - d_t + d_v


@pytest.fixture(scope="module")
def arm() -> PlanarArm:
    cfg = load_config()
    a = PlanarArm.from_config(cfg, true_plant=True)
    return PlanarArm(a.masses, a.inertias, a.lengths, a.coms, GRAVITY)


@pytest.fixture(scope="module")
def states():
    rng = np.random.default_rng(7)
    return [(rng.uniform(-np.pi, np.pi, 3), rng.uniform(-1.0, 1.0, 3)) for _ in range(12)]


def test_mass_matrix_is_symmetric_positive_definite(arm, states):
    for q, _ in states:
        m = arm.mass_matrix(q)
        assert np.array_equal(m, m.T)
        assert np.linalg.eigvalsh(m).min() > 0.0


def test_mass_matrix_matches_the_kinetic_energy(arm, states):
    ref = Lagrange(arm)
    for q, _ in states:
        np.testing.assert_allclose(arm.mass_matrix(q), ref.mass_matrix(q), rtol=0, atol=TOL)


def test_coriolis_and_gravity_match_lagranges_equations(arm, states):
    ref = Lagrange(arm)
    for q, dq in states:
        ours = arm.coriolis_matrix(q, dq) @ dq + arm.gravity_torque(q)
        np.testing.assert_allclose(ours, ref.bias(q, dq), rtol=0, atol=TOL)


def test_mdot_minus_2c_is_skew(arm, states):
    for q, dq in states:
        m_dot = _stencil(lambda h, q=q, dq=dq: arm.mass_matrix(q + h * dq))
        n = m_dot - 2.0 * arm.coriolis_matrix(q, dq)
        np.testing.assert_allclose(n + n.T, 0.0, atol=TOL)


def test_horizontal_plane_has_no_gravity_torque():
    arm = PlanarArm.from_config(load_config())
    assert np.array_equal(arm.gravity_torque(np.array([0.3, -0.2, 1.0])), np.zeros(3))


def test_true_plant_applies_the_plant_factors():
    cfg = load_config()
    nominal, true = PlanarArm.from_config(cfg), PlanarArm.from_config(cfg, true_plant=True)
    np.testing.assert_allclose(true.masses, nominal.masses * np.array(cfg.plant.mass_factors))
    np.testing.assert_allclose(true.inertias, nominal.inertias * np.array(cfg.plant.inertia_factors))
    q = np.array([0.5, 0.4, -0.7])
    assert not np.allclose(true.mass_matrix(q), nominal.mass_matrix(q))


def test_inverse_dynamics_is_m_ddq_plus_bias(arm, states):
    q, dq = states[0]
    ddq = np.array([0.3, -1.0, 2.0])
    expected = arm.mass_matrix(q) @ ddq + arm.coriolis_matrix(q, dq) @ dq + arm.gravity_torque(q)
    np.testing.assert_allclose(arm.inverse_dynamics(q, dq, ddq), expected, rtol=1e-15, atol=1e-15)


def test_link_count_mismatch_is_a_clear_error():
    with pytest.raises(ValueError, match="lengths has 2 entries"):
        PlanarArm([1.0, 1.0, 1.0], [0.1, 0.1, 0.1], [0.2, 0.2], [0.1, 0.1, 0.1])
