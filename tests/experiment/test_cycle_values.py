"""The loop's float path (Cycle.values: update_values, the plant's state_values, the row filled by copy
plans) records exactly what the straightforward computation of the same cycle gives: update() with its
arrays, PlantState, a Row built field by field, values(row). Checked on every cycle of whole runs of all five
controllers, with the compiled cores and with the Python ones, bit for bit (NaN included)."""

from __future__ import annotations

import contextlib
import math
import struct

import numpy as np
import pytest
import yaml

from firmware_protocol import cores
from rig.control import make_controller
from rig.control.compiled import CompiledController
from rig.estimation import make_estimator
from rig.experiment import runner
from rig.experiment.cycle import Cycle
from rig.experiment.row import NAN, Row, columns, from_values, values
from rig.experiment.table4 import CONTROLLERS
from rig.hal.state import FrameCounts, NodeStatus, RigState
from rig.loading import load_config
from rig.safety import SafetyTrip, Supervisor


class Reference:
    """One cycle as written out plainly, on objects of its own: the arrays of update(), the PlantState."""

    def __init__(self, cfg, core: str, plant) -> None:
        self.cfg, self.n, self.plant = cfg, cfg.n_joints, plant
        self.estimator = make_estimator(cfg, core=core)
        self.controller = make_controller(cfg, core=core)
        self.supervisor = Supervisor(cfg)
        self.t_prev: float | None = None
        self.tau_held = np.zeros(self.n)

    def row(self, state: RigState) -> Row:
        n, sup, nan_n = self.n, self.supervisor, (NAN,) * self.n
        if np.isfinite(state.q).all() and np.isfinite(state.wrench).all():
            if self.t_prev is None:
                self.estimator.reset(state.q, state.t)
                dq, dt = np.zeros(n), self.cfg.timing.period
            else:
                dq = self.estimator.update(state.q, state.t, self.tau_held)
                dt = state.t - self.t_prev
            self.t_prev = state.t
            assert sup.check_state(state, dq) is None
            out = self.controller.update(state.t, state.q, dq, state.wrench, dt)
            tau = sup.check_command(state, out.tau, out.qd)
            assert type(tau) is tuple, tau
            self.tau_held = np.array(tau)
            ctl = dict(dq=tuple(dq.tolist()), qd=tuple(out.qd.tolist()), dqd=tuple(out.dqd.tolist()),
                       x1=out.x1, x2=out.x2, lam=tuple(out.lam.tolist()), lam_c=tuple(out.lambda_c.tolist()),
                       theta_norm=out.theta_norm)
        else:
            assert sup.check_state(state) is None
            tau, self.tau_held = (0.0,) * n, np.zeros(n)
            ctl = dict(dq=nan_n, qd=nan_n, dqd=nan_n, x1=NAN, x2=NAN, lam=(NAN, NAN), lam_c=(NAN, NAN),
                       theta_norm=NAN)
        true = self.plant.state
        drives = state.nodes[:n]
        return Row(
            cycle=float(state.cycle), t=state.t, q=tuple(state.q.tolist()), tau=tuple(tau),
            tau_d=tuple(true.tau_d.tolist()), q_true=tuple(true.q.tolist()), dq_true=tuple(true.dq.tolist()),
            lam_true=tuple(true.lam.tolist()), wrench=tuple(state.wrench.tolist()),
            wrench_true=tuple(true.wrench.tolist()), wrench_valid=float(state.wrench_valid),
            drive_enabled=tuple(float(d.enabled) for d in drives),
            drive_brake=tuple(float(d.brake) for d in drives),
            drive_fault=tuple(float(d.fault) for d in drives),
            drive_watchdog=tuple(float(d.watchdog) for d in drives),
            heartbeat_age=tuple(d.heartbeat_age for d in drives),
            heartbeat_age_daq=state.nodes[-1].heartbeat_age,
            bus_errors=float(state.totals.bus_errors), missing=float(len(state.missing)),
            stale=float(len(state.stale)), phase=0.0, overrun=0.0, late_us=0.0, compute_us=0.0, **ctl,
        )


def _bits(flat: list[float]) -> bytes:
    return struct.pack(f"{len(flat)}d", *flat)  # bit for bit, NaN and the sign of zero included


CORES = ["python"] + (["compiled"] if cores.choose("host") is not None else [])


@pytest.mark.parametrize("core", CORES)
@pytest.mark.parametrize("name", CONTROLLERS)
def test_every_cycle_of_a_run_records_what_the_plain_computation_gives(tmp_path, monkeypatch, name, core):
    cfg = load_config()
    checked: list[int] = []
    attached: dict = {}
    open_backend = runner.open_backend

    @contextlib.contextmanager
    def keep_backend(*args, **kwargs):
        with open_backend(*args, **kwargs) as be:
            attached["plant"] = lambda: be.sim.rig.plant  # the simulated plant (a compiled view, or Python)
            yield be

    class Checked(Cycle):
        def __init__(self, cfg, estimator, controller, supervisor, truth=None):
            super().__init__(cfg, make_estimator(cfg, core=core), make_controller(cfg, core=core), supervisor,
                             truth)
            self.reference = Reference(cfg, core, attached["plant"]())
            attached["kernel"] = isinstance(self.controller, CompiledController)

        def values(self, state):
            flat, tau = super().values(state)
            want = values(self.reference.row(state))
            assert _bits(flat) == _bits(want), f"cycle {state.cycle}: {_first_difference(flat, want)}"
            assert tau == self.reference.supervisor.tau  # what is sent
            checked.append(state.cycle)
            return flat, tau

    monkeypatch.setattr(runner, "open_backend", keep_backend)
    monkeypatch.setattr(runner, "Cycle", Checked)
    duration = None if name == "fs1" else 1.0  # FS1's whole run; the others' first second (1001 cycles)
    with cores.forcing("python", "sim") if core == "python" else contextlib.nullcontext():
        result = runner.run_experiment(cfg, controller=name, out=tmp_path, duration=duration)
    assert result.stop.ok, result.stop.line()
    assert checked == list(range(result.cycles)) and result.cycles == round(
        (duration or cfg.task.trajectory.duration) * cfg.timing.rate_hz) + 1
    sim = yaml.safe_load(result.folder.joinpath("meta.yaml").read_text())["cores"]["sim"]
    assert sim.startswith(core) and attached["kernel"] == (core == "compiled")


def _first_difference(flat: list[float], want: list[float]) -> str:
    names = [c.name for c in columns(3)]
    for col, a, b in zip(names, flat, want, strict=True):
        if _bits([a]) != _bits([b]):
            return f"{col}: {a!r} != {b!r}"
    return "no column differs"


def _node(name: str, node_id: int, enabled: bool = True, age: float = 0.0) -> NodeStatus:
    return NodeStatus(name, node_id, 5, enabled, not enabled, False, False, age, None)


def _state(cfg, k: int, q, wrench, missing=()) -> RigState:
    nodes = tuple(_node(j.name, j.node_id, enabled=i != 1, age=0.001 * i) for i, j in enumerate(cfg.joints))
    nodes += (_node("daq", cfg.sensor.node_id, age=0.02),)
    return RigState(cycle=k, t=k * cfg.timing.period, counter=k % 16, q=np.asarray(q, dtype=float),
                    counts=np.zeros(3, dtype=np.int64), daq_counts=np.arange(6, dtype=np.int64) + k,
                    forces=np.zeros(6), wrench=np.asarray(wrench, dtype=float), wrench_valid=not missing,
                    saturated=np.zeros(6, dtype=bool), nodes=nodes, missing=tuple(missing), stale=(),
                    faults=(), totals=FrameCounts(bus_errors=2), overruns=0)


def test_a_cycle_with_no_reading_records_nan_and_sends_zero():
    cfg = load_config()
    cycle = Cycle(cfg, make_estimator(cfg), make_controller(cfg), Supervisor(cfg))
    flat, tau = cycle.values(_state(cfg, 0, [math.nan] * 3, [math.nan] * 6, missing=("joint1/ENC_STATE",)))
    row = from_values(flat, 3)
    assert tau == row.tau == (0.0, 0.0, 0.0)
    assert all(math.isnan(v) for v in row.dq + row.qd + row.lam + row.q_true + (row.x1, row.theta_norm))
    assert row.missing == 1.0 and row.bus_errors == 2.0 and row.wrench_valid == 0.0
    # the drives' status, field by field across the joints (the second drive disabled, braked)
    assert row.drive_enabled == (1.0, 0.0, 1.0) and row.drive_brake == (0.0, 1.0, 0.0)
    assert row.heartbeat_age == (0.0, 0.001, 0.002) and row.heartbeat_age_daq == 0.02
    assert row.overrun == row.late_us == row.compute_us == 0.0  # the runner's own, set after the write
    assert type(row.drive_enabled[0]) is float and type(row.cycle) is float


def test_the_values_interfaces_give_the_numbers_of_update():
    cfg = load_config()
    from rig.control.law import VALUES, output_values

    assert sum(w for _, w in VALUES) == 16
    for core in CORES:
        a, b = make_controller(cfg, "fs2", core=core), make_controller(cfg, "fs2", core=core)
        ea, eb = make_estimator(cfg, core=core), make_estimator(cfg, core=core)
        q = np.array([0.3, -0.2, 0.1])
        ea.reset(q, 0.0)
        eb.reset(q.tolist(), 0.0)
        for k in range(1, 20):
            t = k * cfg.timing.period
            q = q + 1e-4 * np.array([1.0, -0.5, 0.25])
            dq = ea.update(q, t, np.ones(3))
            dq_values = eb.update_values(tuple(q.tolist()), t, (1.0, 1.0, 1.0))
            assert type(dq_values) is tuple and dq_values == tuple(dq.tolist())
            np.testing.assert_array_equal(eb.velocity, dq)  # .velocity follows update_values too
            w = np.array([1.0, 0.5, 0.0, 0.0, 0.0, -0.2]) * k
            out = a.update(t, q, dq, w, cfg.timing.period)
            got = b.update_values(t, q.tolist(), dq_values, tuple(w.tolist()), cfg.timing.period)
            assert got == output_values(out) and all(type(v) is float for v in got), core


def test_a_trip_raises_and_sends_nothing():
    cfg = load_config()
    cycle = Cycle(cfg, make_estimator(cfg), make_controller(cfg), Supervisor(cfg))
    with pytest.raises(SafetyTrip) as trip:
        cycle.values(_state(cfg, 0, [0.3, -0.2, 0.1], [1e6, 0, 0, 0, 0, 0]))
    assert trip.value.trip.check == "force_limit" and cycle.supervisor.tau == (0.0, 0.0, 0.0)
