"""Free space (task.constraint null): the model, the simulated plant, the supervisor and the runner."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml

from firmware_protocol import codec
from rig.config import DEFAULT_CONFIG, ConfigError
from rig.experiment.runner import run_experiment
from rig.loading import config_from_dict
from rig.model.dynamics import PlanarArm
from rig.model.free import free_acceleration
from rig.safety import Supervisor
from sim_backend.free_plant import FreePlant
from sim_backend.simrig import SimRig

M = codec.messages


def free_config(changes: dict | None = None):
    data = yaml.safe_load(DEFAULT_CONFIG.read_text(encoding="utf-8"))
    data["task"]["constraint"] = None
    data["task"]["disturbance"]["enabled"] = False
    for path, value in (changes or {}).items():
        node = data
        *parents, leaf = path.split(".")
        for key in parents:
            node = node[key]
        node[leaf] = copy.deepcopy(value)
    return config_from_dict(data, "free.yaml")


FRICTIONLESS = {"plant.viscous_friction": [0.0] * 3, "plant.coulomb_friction": [0.0] * 3}


def test_the_free_plants_closed_form_is_the_models_forward_dynamics():
    cfg = free_config()
    plant = FreePlant(cfg)
    rng = np.random.default_rng(0)
    arm = PlanarArm.from_config(cfg, true_plant=True)
    for _ in range(50):
        q, dq, u = rng.uniform(-3, 3, 3), rng.uniform(-3, 3, 3), rng.uniform(-1, 1, 3)
        ours = plant.acceleration(q, dq, u)
        ref = free_acceleration(arm, q, dq, u - plant.friction_torque(dq))
        assert np.abs(ours - ref).max() <= 1e-12 * max(1.0, np.abs(ref).max())


def test_free_motion_conserves_energy_to_the_integrators_order():
    """No friction, no input: ½ q̇ᵀMq̇ is conserved up to RK4's truncation, O(h⁴) globally.

    The drift over 5 s at h = 1 ms is measured at ~6e-13 of E; a missing or wrong force term would drift
    at O(1) whatever h. So the bound is 1e-10 of E (two orders above the measurement, ten below a model
    error), and halving h must shrink the drift by ~2⁴ (between 8 and 32: rounding blurs the exact 16).
    """
    drifts = []
    for substeps in (1, 2):
        plant = FreePlant(free_config({**FRICTIONLESS, "plant.substeps": substeps}))
        plant.reset([0.3, 0.5, -0.4], [1.0, -1.5, 2.0])
        e0 = plant.energy()
        for _ in range(5000):
            plant.step((0.0, 0.0, 0.0), 1e-3)
        drifts.append(abs(plant.energy() - e0) / e0)
    assert drifts[0] < 1e-10
    assert 8 < drifts[0] / drifts[1] < 32


def test_a_free_space_simulated_rig_conserves_energy_through_its_nodes():
    """The SimRig behind its frames: drives enabled, brakes off, zero torque commanded every SYNC."""
    rig = SimRig(free_config(FRICTIONLESS))
    assert rig.core.startswith("python (free space")  # the compiled core models the rule only, and says so
    rig.boot(0.0)
    for command in (codec.NmtCommand.ENABLE, codec.NmtCommand.BRAKE_OFF):
        rig.handle(*codec.encode(M.NMT(command, 0)))
    rig.plant.reset([0.2, 0.9, -0.6], [-1.2, 0.8, 1.5])
    e0 = rig.plant.energy()
    for k in range(2000):
        rig.handle(*codec.encode(M.SYNC(counter=k % 16)))
        rig.handle(*codec.encode(M.TORQUE_CMD(0.0, 0.0, 0.0, k % 16)))
    assert rig.syncs == 2000
    assert abs(rig.plant.energy() - e0) < 1e-10 * e0  # as above: RK4 at 1 ms, no force left out
    state = rig.plant.state
    assert not np.any(state.lam) and not np.any(state.wrench)  # nothing touches the tip


def test_brakes_hold_every_joint_where_it_is():
    rig = SimRig(free_config())
    rig.boot(0.0)
    rig.handle(*codec.encode(M.NMT(codec.NmtCommand.ENABLE, 0)))  # enabled, brakes still on
    rig.plant.reset([0.2, 0.9, -0.6], [-1.2, 0.8, 1.5])
    for k in range(10):
        rig.handle(*codec.encode(M.SYNC(counter=k % 16)))
    s = rig.plant.state
    assert s.q.tolist() == [0.2, 0.9, -0.6] and not np.any(s.dq)
    assert rig.plant.t == pytest.approx(10 * rig.period)


def test_the_supervisor_has_no_constraint_force_checks_in_free_space():
    rule = Supervisor(config_from_dict(yaml.safe_load(DEFAULT_CONFIG.read_text(encoding="utf-8"))))
    free = Supervisor(free_config())
    assert np.isfinite(rule.limits.fx_max) and np.isinf(free.limits.fx_max) and np.isinf(free.limits.mz_max)
    for name in ("q_low", "q_high", "dq_max", "tau_max", "wrench_max"):  # every other limit as configured
        assert np.array_equal(getattr(rule.limits, name), getattr(free.limits, name))
    assert free.limits.tracking_max == rule.limits.tracking_max


def test_the_experiment_refuses_free_space_in_one_line(tmp_path):
    with pytest.raises(ConfigError, match=r"task.constraint is null \(free space\).*needs the rule"):
        run_experiment(free_config(), out=tmp_path)
    assert not list(tmp_path.iterdir())  # refused before a run folder was made
