"""Physical consistency: a real arm behind the base parameters, or the nearest one when there is none."""

from __future__ import annotations

import numpy as np

from rig.identify.physical import make_consistent
from rig.loading import load_config
from rig.model.dynamics import PlanarArm

from .synthetic import true_parameters


def test_a_physical_estimate_is_kept_and_an_arm_reproduces_it():
    cfg = load_config()
    _, base, truth = true_parameters(cfg)
    cov = np.diag((1e-3 * np.abs(truth) + 1e-6) ** 2)
    result = make_consistent(base, truth, cov, PlanarArm.from_config(cfg))
    assert not result.projected
    assert np.allclose(result.parameters, truth, rtol=1e-9, atol=0)
    arm = result.arm
    assert np.all(arm.masses > 0) and np.all(arm.inertias > 0)
    assert np.all((arm.coms > 0) & (arm.coms < base.lengths))


def test_an_estimate_no_arm_can_have_is_moved_to_the_nearest_physical_one_and_says_how_far():
    """MX3 < 0 would need a negative mass at the last link: no arm has it."""
    cfg = load_config()
    _, base, truth = true_parameters(cfg)
    bad = truth.copy()
    mx3 = base.names.index("MX3")
    bad[mx3] = -0.05
    std = 1e-2 * np.abs(truth) + 1e-6
    result = make_consistent(base, bad, np.diag(std ** 2), PlanarArm.from_config(cfg))
    assert result.projected
    arm = result.arm
    assert np.all(arm.masses > 0) and np.all(arm.inertias > 0)  # a real arm
    assert result.parameters[mx3] > 0
    assert abs(result.moved[mx3]) > 1.0  # moved beyond its uncertainty, and it says so
    rebuilt = base.parameters(arm.arm(base.lengths, base.gravity))[: base.n_inertial]
    assert np.allclose(rebuilt, result.parameters[: base.n_inertial], rtol=1e-9, atol=0)
