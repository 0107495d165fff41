"""The return to the start (issue 21 item 3) on the embedded simulated rig: an arm that powered up at the
trajectory's end is homed there, moves back along the rule, and the experiment that follows is the one a
run from the start gives; poses it must not move from are refused before anything moves; a fault during
the approach ends in the safe state like any other."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from mcap.reader import make_reader

from rig.experiment.approach import APPROACH, EXPERIMENT, HOLD, ApproachError, duration_for, plan_approach
from rig.experiment.runner import run_experiment
from rig.export.mcap import write_mcap
from rig.homing.home import home
from rig.loading import with_faults
from rig.model.constraint import LineConstraint
from rig.model.rule_pose import pose_at
from rig.runlog import RunFolder, read_samples


def _from_the_end(run_cfg, tmp_path):
    plant = run_cfg.plant.model_copy(update={"power_up": "end"})
    homing = run_cfg.homing.model_copy(update={"zero_file": str(tmp_path / "zero.yaml")})
    cfg = run_cfg.model_copy(update={"plant": plant, "homing": homing})
    home(cfg, "end", backend="sim")  # the operator homes the arm where it is, at the end mark
    return cfg


def test_the_quintics_peaks_meet_their_limits():
    T = duration_for(1.0, 0.5, 100.0)  # velocity-bound: T = 1.875 * 1 / 0.5
    assert T == pytest.approx(3.75)
    s = np.linspace(0.0, 1.0, 100001)  # the quintic's own derivatives, sampled finely
    vel = 30 * s**2 * (1 - s) ** 2 / T
    assert vel.max() == pytest.approx(0.5, rel=1e-6)
    T = duration_for(1.0, 100.0, 2.0)  # acceleration-bound: T² = 5.7735 * 1 / 2
    acc = np.abs(60 * s - 180 * s**2 + 120 * s**3) / T**2
    assert acc.max() == pytest.approx(2.0, rel=1e-6)


def test_a_run_from_the_end_approaches_then_runs_the_experiment(run_cfg, tmp_path):
    cfg = _from_the_end(run_cfg, tmp_path)
    result = run_experiment(cfg, controller="nom", backend="sim", out=tmp_path / "a", exact_out=True)
    assert result.stop.ok, result.stop.line()
    rows = read_samples(result.folder / RunFolder.SAMPLES)
    phase, t = rows["phase"], rows["t"]
    moving, held, experiment = phase == APPROACH, phase == HOLD, phase == EXPERIMENT
    assert moving.any() and held.any() and experiment.sum() == 4001  # the 4 s at 1 kHz, both ends
    assert (t[~experiment] < 0).all() and t[experiment][0] == 0.0
    assert np.all(np.diff(t) > 0)  # one time axis through both phases
    write_mcap(result.folder, tmp_path / "run.mcap")  # the phases are marked in the MCAP too
    with open(tmp_path / "run.mcap", "rb") as f:
        marked = [json.loads(m.data)["phase"] for _, ch, m in make_reader(f).iter_messages()
                  if ch.topic == "/loop"]
    np.testing.assert_array_equal(marked, phase)
    start = pose_at(cfg, "start")
    q1 = rows["q1"][experiment][0]
    assert abs(q1 - start[0]) <= cfg.approach.settle_position_rad  # the experiment began settled at start
    direct = run_experiment(run_cfg, controller="nom", backend="sim", out=tmp_path / "b", exact_out=True)
    # Table 4 over the experiment alone. It starts settled within settle_position_rad (5 mrad) of the start
    # instead of on it, with the estimator freshly reset: the first ~0.1 s of tracking differ; τd is timed
    # from the drives' enable, so it is the same disturbance. 5 % covers that start (measured: 1 %).
    for key in ("L2_rad", "E_tau_Nms", "E_lambda"):
        assert result.metrics[key] == pytest.approx(direct.metrics[key], rel=0.05), key


def test_refuses_a_pose_off_the_rule_and_one_on_the_other_branch(run_cfg):
    cfg = run_cfg
    q = pose_at(cfg, 0.1)
    off = q + np.radians([0.0, 2.0, -2.0])  # link 3 keeps its angle, the tip leaves the line by mm
    with pytest.raises(ApproachError, match=r"off the rule .* mm from it"):
        plan_approach(cfg, off)
    con = LineConstraint.from_config(cfg)
    x, y, _ = con.end_effector(q)
    other = con.inverse_kinematics(x, y, "negative")  # the same tip, the other elbow
    assert con.branch_of(other) != con.branch
    with pytest.raises(ApproachError, match="other elbow branch"):
        plan_approach(cfg, other)
    assert plan_approach(cfg, pose_at(cfg, "start")) is None  # at the start already: nothing to do
    assert plan_approach(cfg, q).q1_to == pytest.approx(pose_at(cfg, "start")[0])


def test_no_approach_refuses_instead_of_moving(run_cfg, tmp_path):
    cfg = _from_the_end(run_cfg, tmp_path)
    cfg = cfg.model_copy(update={"approach": cfg.approach.model_copy(update={"enabled": False})})
    result = run_experiment(cfg, controller="nom", backend="sim", out=tmp_path / "a", exact_out=True)
    assert not result.stop.ok and "approach.enabled is false" in result.stop.reason
    assert result.cycles == 0 and len(read_samples(result.folder / RunFolder.SAMPLES)["t"]) == 0


def test_a_fault_during_the_approach_ends_in_the_safe_state(run_cfg, tmp_path, captured_sim, safe_state):
    cfg = with_faults(_from_the_end(run_cfg, tmp_path), ["drive_fault:node=joint2,after=1.0"])
    result = run_experiment(cfg, controller="nom", backend="sim", out=tmp_path / "a", exact_out=True)
    assert not result.stop.ok and result.cycles == 0  # no experiment cycle ran
    assert "joint2" in result.stop.line(), result.stop.line()
    reached, tail = safe_state(captured_sim[0])
    assert reached, tail
    assert math.isfinite(result.stop.t or 0.0)


def test_jog_moves_the_tip_to_a_mark_and_brakes_it_there(run_cfg, tmp_path, captured_sim, safe_state):
    from rig.experiment.jog import jog

    done = jog(run_cfg, 0.1, backend="sim")  # a fresh embedded rig: at the start, homed at the factory
    # read through the encoders: a count is 64 µrad, 0.03 mm at the tip 0.5 m out, on each of three joints
    assert done.moved and abs(done.before_m) < 1e-4
    # settled within approach.settle_position_rad (5 mrad) of q1: about 2.5 mm at the tip, 0.5 m out
    assert done.after_m == pytest.approx(0.1, abs=3e-3)
    assert safe_state(captured_sim[0])[0]
    assert not jog(run_cfg, "start", backend="sim").moved  # there already: nothing moves
