"""The reference of Section 7.1: end points, rest at both ends, analytic derivatives, on the constraint.

Derivatives are checked by a 5-point stencil in time, h = 1e-3 s: qd is smooth with time derivatives of
order (1.2 rad)·(few/T)^k, so truncation ≈ h⁴/30·O(1) ≈ 1e-13 and rounding ≈ ε/h ≈ 2e-13 (1e-9 each).
"""

import numpy as np
import pytest

from rig.loading import load_config
from rig.model.constraint import LineConstraint
from rig.model.reference import JointReference


def _stencil(f, h=1e-3):
    return (f(-2 * h) - 8 * f(-h) + 8 * f(h) - f(2 * h)) / (12 * h)


@pytest.fixture(scope="module")
def ref():
    return JointReference.from_config(load_config())


def test_starts_and_ends_at_rest_on_the_points(ref):
    cfg = load_config()
    con = ref.constraint
    for t, point in ((0.0, cfg.task.trajectory.start), (ref.duration, cfg.task.trajectory.end)):
        q, dq, ddq = ref(t)
        assert con.end_effector(q)[:2] == pytest.approx(point, abs=1e-12)
        np.testing.assert_array_equal(dq, 0.0)
        np.testing.assert_allclose(ddq, 0.0, atol=1e-15)
    for t in (-1.0, ref.duration + 2.0):  # held outside [0, T]
        q, dq, ddq = ref(t)
        assert q[0] == (ref.q1_start if t < 0 else ref.q1_end)
        assert not dq.any() and not ddq.any()


def test_q1_is_monotonic_quintic(ref):
    t = np.linspace(0, ref.duration, 401)
    q1 = np.array([ref.q1(ti)[0] for ti in t])
    assert np.all(np.diff(q1) * np.sign(ref.q1_end - ref.q1_start) > 0)
    assert ref.q1(ref.duration / 2)[0] == pytest.approx(0.5 * (ref.q1_start + ref.q1_end), abs=1e-15)


def test_derivatives_are_analytic_and_right(ref):
    for t in np.linspace(0.1, ref.duration - 0.1, 17):
        q, dq, ddq = ref(t)
        np.testing.assert_allclose(dq, _stencil(lambda h, t=t: ref(t + h)[0]), atol=1e-9)
        np.testing.assert_allclose(ddq, _stencil(lambda h, t=t: ref(t + h)[1]), atol=1e-9)


def test_reference_respects_the_constraint_to_second_order(ref):
    con: LineConstraint = ref.constraint
    for t in np.linspace(0.0, ref.duration, 21):
        q, dq, ddq = ref(t)
        np.testing.assert_allclose(con.phi(q), 0.0, atol=1e-12)
        np.testing.assert_allclose(con.jacobian(q) @ dq, 0.0, atol=1e-12)
        np.testing.assert_allclose(con.jacobian(q) @ ddq + con.jacobian_dot(q, dq) @ dq, 0.0, atol=1e-12)
