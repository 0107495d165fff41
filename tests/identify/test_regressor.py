"""The base regressor against the model's inverse dynamics and against pinocchio's joint-torque regressor."""

from __future__ import annotations

import numpy as np
import pytest

from rig.identify.regressor import BaseSet
from rig.model.dynamics import PlanarArm

LENGTHS = (0.203, 0.203, 0.240)


def _random_arm(rng: np.random.Generator, gravity=(0.0, 0.0)) -> PlanarArm:
    lengths = np.array(LENGTHS)
    return PlanarArm(rng.uniform(0.3, 3.0, 3), rng.uniform(1e-3, 0.2, 3), lengths,
                     rng.uniform(0.0, 1.0, 3) * lengths, gravity)


def _states(rng: np.random.Generator, n: int = 200):
    return rng.uniform(-np.pi, np.pi, (n, 3)), rng.uniform(-4, 4, (n, 3)), rng.uniform(-30, 30, (n, 3))


@pytest.mark.parametrize("gravity", [(0.0, 0.0), (2.0, -9.5)])
def test_regressor_times_base_parameters_is_the_models_inverse_dynamics(gravity):
    rng = np.random.default_rng(24)
    for _ in range(10):
        arm = _random_arm(rng, gravity)
        base = BaseSet.of(arm, 1e-3)
        q, dq, ddq = _states(rng)
        ours = base.torques(base.parameters(arm), q, dq, ddq)
        model = np.array([arm.inverse_dynamics(a, b, c) for a, b, c in zip(q, dq, ddq, strict=True)])
        # to rounding: |τ| here is up to ~1e2 N·m and the terms are a few dozen products of O(1) numbers
        scale = np.abs(model).max()
        assert np.abs(ours - model).max() <= 64 * np.finfo(float).eps * scale
        m = base.mass_matrix(base.parameters(arm), q[0])
        assert np.abs(m - arm.mass_matrix(q[0])).max() <= 64 * np.finfo(float).eps * np.abs(m).max()


def test_the_base_set_is_minimal_and_friction_is_per_joint():
    rng = np.random.default_rng(3)
    arm = _random_arm(rng)
    base = BaseSet.of(arm, 1e-3)
    assert base.names == ("ZZ1", "ZZ2", "ZZ3", "MX2", "MX3", "FV1", "FV2", "FV3", "FC1", "FC2", "FC3")
    y = base.regressor(*_states(rng)).reshape(-1, base.size)
    assert np.linalg.matrix_rank(y) == base.size  # no column is a combination of the others
    q, dq, ddq = _states(rng, 5)
    pi = np.zeros(base.size)
    pi[base.names.index("FV2")], pi[base.names.index("FC3")] = 0.01, 0.004
    tau = base.torques(pi, q, dq, ddq)
    assert np.allclose(tau[:, 0], 0.0) and np.allclose(tau[:, 1], 0.01 * dq[:, 1])
    assert np.allclose(tau[:, 2], 0.004 * np.tanh(dq[:, 2] / 1e-3))


def _pinocchio_model(pin, arm: PlanarArm, gravity=(0.0, 0.0)):
    """Three revolute z joints in a row, link i's centre of mass at (r_i, 0, 0) of its joint's frame."""
    model = pin.Model()
    parent = 0
    for i in range(arm.n):
        offset = pin.SE3(np.eye(3), np.array([arm.lengths[i - 1] if i else 0.0, 0.0, 0.0]))
        parent = model.addJoint(parent, pin.JointModelRZ(), offset, f"joint{i + 1}")
        inertia = np.diag([1e-4, 1e-4, arm.inertias[i]])  # about the centre of mass; zz acts in the plane
        model.appendBodyToJoint(parent, pin.Inertia(arm.masses[i], np.array([arm.coms[i], 0, 0]), inertia),
                                pin.SE3.Identity())
    model.gravity.linear = np.array([*gravity, 0.0])  # the field, as arm.gravity
    return model


def test_against_pinocchio_joint_torque_regressor():
    pin = pytest.importorskip("pinocchio", reason="pinocchio (the pin package, test extra) is not installed")
    rng = np.random.default_rng(7)
    for gravity in ((0.0, 0.0), (1.5, -9.0)):
        arm = _random_arm(rng, gravity)
        model = _pinocchio_model(pin, arm, gravity)
        data = model.createData()
        standard = np.concatenate([model.inertias[i].toDynamicParameters() for i in range(1, 4)])
        base = BaseSet.of(arm, 1e-3)
        pi = base.parameters(arm)
        stacked = []
        for q, dq, ddq in zip(*_states(rng, 40), strict=True):
            y_pin = pin.computeJointTorqueRegressor(model, data, q, dq, ddq)
            stacked.append(y_pin)
            ours = base.regressor(q[None], dq[None], ddq[None])[0] @ pi
            assert np.abs(ours - y_pin @ standard).max() <= 1e-12 * max(1.0, np.abs(ours).max())
        # pinocchio's 30 standard columns span 7 directions in the plane: our 5 and the links' lateral first
        # moments (centres of mass off the link's axis), which rig.model.dynamics does not model; 8 and 9
        # with gravity (link 1's moments). The rank is the base set's size of the general planar arm.
        rank = np.linalg.matrix_rank(np.vstack(stacked), tol=1e-9)
        assert rank == (7 if gravity == (0.0, 0.0) else 9)
