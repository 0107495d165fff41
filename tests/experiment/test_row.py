"""The row type: columns generated from its fields; Cycle.step driven alone with hand-made states."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rig.control import make_controller
from rig.estimation import make_estimator
from rig.experiment.cycle import Cycle
from rig.experiment.row import FIELDS, Row, columns, values
from rig.hal.state import FrameCounts, NodeStatus, RigState
from rig.loading import load_config
from rig.safety import SafetyTrip, Supervisor

KEPT = ["cycle", "t", "q1", "q3", "dq1", "qd1", "dqd3", "x1", "x2", "tau1", "tau_d2", "q_true1",
        "dq_true3", "lambda1", "lambda2", "lambda_c1", "lambda_c2", "Fx", "Mz", "wrench_valid", "theta_norm",
        "compute_us", "missing", "stale", "overrun"]


def test_the_columns_the_lab_reads_keep_their_names_and_units():
    cols = columns(3)
    names = [c.name for c in cols]
    assert len(names) == len(set(names))
    for name in KEPT:
        assert name in names, name
    unit = {c.name: c.unit for c in cols}
    assert unit["q2"] == "rad" and unit["dq2"] == "rad/s" and unit["tau3"] == "N·m"
    assert unit["Fx"] == "N" and unit["Mz"] == "N·m" and unit["Fx_true"] == "N"
    assert unit["lambda1"] == "N" and unit["lambda2"] == "N·m" and unit["compute_us"] == "µs"


def test_a_row_flattens_in_column_order():
    fields = {}
    for name, (kind, _) in FIELDS.items():
        width = {"1": 1, "n": 3, "2": 2, "6": 6}[kind]
        base = float(len(fields))
        fields[name] = base if width == 1 else tuple(base + i / 10 for i in range(width))
    row = Row(**fields)
    flat = values(row)
    cols = [c.name for c in columns(3)]
    assert len(flat) == len(cols)
    assert flat[cols.index("q2")] == fields["q"][1]
    assert flat[cols.index("lambda_true2")] == fields["lam_true"][1]
    assert flat[cols.index("My_true")] == fields["wrench_true"][4]
    assert flat[cols.index("late_us")] == fields["late_us"]


def _node(name: str, node_id: int, age: float = 0.0) -> NodeStatus:
    return NodeStatus(name, node_id, 5, True, False, False, False, age, None)


def _state(cfg, k: int, q, wrench) -> RigState:
    nodes = tuple(_node(j.name, j.node_id) for j in cfg.joints) + (_node("daq", cfg.sensor.node_id, 0.01),)
    zeros = np.zeros(6)
    return RigState(cycle=k, t=k * cfg.timing.period, counter=k % 16, q=np.asarray(q, dtype=float),
                    counts=np.zeros(3, dtype=np.int64), daq_counts=np.zeros(6, dtype=np.int64), forces=zeros,
                    wrench=np.asarray(wrench, dtype=float), wrench_valid=True,
                    saturated=np.zeros(6, dtype=bool), nodes=nodes, missing=(), stale=(), faults=(),
                    totals=FrameCounts(), overruns=0)


def test_step_alone_gives_the_command_the_controller_computes():
    cfg = load_config()
    from rig.model.reference import JointReference

    ref = JointReference.from_config(cfg)
    step = Cycle(cfg, make_estimator(cfg), make_controller(cfg), Supervisor(cfg))
    twin = make_controller(cfg)  # the same law fed the same inputs, outside the cycle
    for k in range(5):
        q = ref(k * cfg.timing.period)[0]
        row = step.step(_state(cfg, k, q, np.zeros(6)))
        want = twin.update(k * cfg.timing.period, q, np.zeros(3) if k == 0 else step.estimator.velocity,
                           np.zeros(6), cfg.timing.period)
        np.testing.assert_array_equal(row.tau, want.tau)  # the same floats: no clamp at these torques
        assert row.q == tuple(q.tolist()) and all(math.isnan(v) for v in row.q_true)  # no truth given
        assert row.heartbeat_age_daq == 0.01


def test_a_state_beyond_a_limit_trips_before_the_controller():
    cfg = load_config()
    step = Cycle(cfg, make_estimator(cfg), make_controller(cfg), Supervisor(cfg))
    with pytest.raises(SafetyTrip) as trip:
        step.step(_state(cfg, 0, [math.radians(170), 0.5, -0.5], np.zeros(6)))
    assert trip.value.trip.check == "joint_position"
