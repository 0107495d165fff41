"""All five controllers through the whole 4 s experiment over the bus, with Table 3's gains (issue 6)."""

from __future__ import annotations

import numpy as np
import pytest

from rig.experiment.runner import run_experiment
from rig.experiment.table4 import CONTROLLERS
from rig.loading import load_config
from rig.model.constraint import LineConstraint
from rig.model.reference import JointReference
from rig.runlog import RunFolder, read_samples
from rig.sensor.equations import axis_ranges


@pytest.fixture(scope="module")
def cfg():
    base = load_config()
    return base.model_copy(update={"bus": base.bus.model_copy(update={
        "can": base.bus.can.model_copy(update={"channel": "exp-five"})})})


@pytest.fixture(scope="module")
def runs(cfg, tmp_path_factory):
    out = tmp_path_factory.mktemp("five")
    results = {name: run_experiment(cfg, controller=name, out=out) for name in CONTROLLERS}
    return {name: (r, read_samples(r.folder / RunFolder.SAMPLES)) for name, r in results.items()}


def _error_bound(cfg) -> float:
    """A bounded-input bound on |x1| from the reduced error dynamics of eq. (8).

    With A_L x2' = -k0 x2 + w and |w| <= |tau_d|max * max||L||_1 plus the model error, x2 stays below
    |w|/k0 and x1 = x2/p below |w|/(k0 p). The model error is taken as large as the disturbance itself
    (the plant's factors are ~10-20 % of torques that peak near the disturbance's size), so w doubles.
    """
    constraint = LineConstraint.from_config(cfg)
    ref = JointReference.from_config(cfg)
    l1 = max(float(np.abs(constraint.L(ref(t)[0])).sum()) for t in np.linspace(0, 4, 81))
    w = 2 * max(abs(a) for a in cfg.task.disturbance.amplitudes) * l1
    return w / (cfg.control.k0 * cfg.control.p)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_each_controller_completes_stably(runs, cfg, name):
    result, cols = runs[name]
    assert result.stop.ok, result.stop.line()
    assert len(cols["t"]) == 4001
    assert np.max(np.abs(cols["x1"])) < _error_bound(cfg)
    assert np.max(cols["theta_norm"]) <= cfg.control.m_theta + 1e-12
    torque_limit = min(j.motor.torque_limit for j in cfg.joints)
    assert np.max(np.abs([cols[f"tau{i}"] for i in (1, 2, 3)])) < torque_limit
    # The constraint force stays inside the sensor's range (Table 1) on both of lambda's axes.
    ranges = axis_ranges(cfg.sensor.d1, cfg.sensor.d2, cfg.sensor.cell_range)
    assert np.max(np.abs(cols["Fx"])) < ranges[0] and np.max(np.abs(cols["Mz"])) < ranges[5]
    assert np.all(cols["wrench_valid"] == 1.0)
    assert result.metrics["missing_frames"] == 0


def test_adaptive_case_1_beats_nominal_on_the_full_experiment(runs):
    l2 = {name: runs[name][0].metrics["L2_rad"] for name in CONTROLLERS}
    assert l2["fs1"] < l2["nom"] and l2["nn1"] < l2["nom"], l2


def test_measured_velocity_follows_the_plant(runs, cfg):
    """The configured estimator, fed the encoder over the bus, tracks the plant's true joint velocity."""
    _, cols = runs["fs1"]
    err = cols["dq1"] - cols["dq_true1"]
    # The bench (bench/velocity.py) puts the default estimator's RMS error near 1e-3 rad/s on this motion
    # at this resolution; allow 5x for the closed loop's extra high-frequency content.
    assert np.sqrt(np.mean(err[50:] ** 2)) < 5e-3
