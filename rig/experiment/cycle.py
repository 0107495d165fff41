"""One control cycle after the state is in: estimate q̇, supervise, control; the row that records it.

`Cycle.values(state)` is the whole host computation of a cycle except the bus, read forward: the state's
q -> the estimator's q̇ -> the supervisor's state check -> the controller's command -> the supervisor's
command check -> the command to send. It returns the record's row as flat floats (row.columns' order, the
loop's own fields LOOP_FIELDS zero: the runner writes them, with `loop_fields`) and that command, or raises
SafetyTrip, in which case nothing of that cycle is sent. `Cycle.step(state)` is the same cycle as a Row.
It holds no I/O, so it can be driven by a test with hand-made states.

The loop makes no array per cycle: the estimator and the controller give their numbers as floats
(`update_values`, the same computation as `update`), the simulated plant its truth as a flat tuple
(`state_values`), and the row is one list, each piece written where row.layout (FIELDS) puts it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import NamedTuple, Protocol

from rig.config import RigConfig
from rig.control.law import VALUES as CONTROL_VALUES
from rig.floats import floats
from rig.hal.state import NodeStatus, RigState
from rig.safety import SafetyTrip, Supervisor, Trip
from rig.safety.stops import stalled

from . import row as rowmod
from .row import NAN, Row

Layout = Sequence[tuple[str, int]]  # (name, how many floats) in the order of a flat tuple
Plan = tuple[tuple[slice, slice], ...]  # (where in the row, where in the source) per contiguous run
Floats = tuple[float, ...]


class LoopEstimator(Protocol):
    """What the loop asks of an estimator (rig.estimation's, the reference or the compiled one)."""

    core: str  # "compiled" or "python": which implementation it is (meta.yaml's cores)

    def reset(self, q: Sequence[float], t: float) -> None: ...

    def update_values(self, q: Sequence[float], t: float, tau: Floats | None = None) -> Floats:
        """q̇ (n floats) at sample (q, t), given the torque held since the last one (model-based ones)."""
        ...


class LoopController(Protocol):
    """What the loop asks of a controller (rig.control's law, the reference or the compiled one)."""

    core: str

    def update_values(self, t: float, q: Sequence[float], dq: Sequence[float], wrench: Sequence[float],
                      dt: float) -> Floats:
        """The law's outputs as rig.control.law.VALUES' flat floats (tau, qd, ... where VALUES puts them)."""
        ...


class Truth(NamedTuple):
    """The simulated plant's true state now, as floats (simulation only; None on the rig)."""

    values: Callable[[], Sequence[float]]  # the flat state, laid out as `layout`
    layout: Layout  # (PlantState field, length) in the order of values()


# Row field <- the source field it records
_CONTROL = {"qd": "qd", "dqd": "dqd", "x1": "x1", "x2": "x2", "lam": "lam", "lam_c": "lambda_c",
            "theta_norm": "theta_norm"}  # tau: the supervisor's clamped command, not the law's
_TRUTH = {"tau_d": "tau_d", "q_true": "q", "dq_true": "dq", "lam_true": "lam", "wrench_true": "wrench"}
_NODES = {"drive_enabled": "enabled", "drive_brake": "brake", "drive_fault": "fault",
          "drive_watchdog": "watchdog", "heartbeat_age": "heartbeat_age"}  # per drive, from NodeStatus


def source_slice(source: Layout, name: str) -> slice:
    """Where field `name` sits in a flat tuple laid out as `source`."""
    at = 0
    for field, width in source:
        if field == name:
            return slice(at, at + width)
        at += width
    raise KeyError(name)


def copy_plan(source: Layout, fields: Mapping[str, str], at: Mapping[str, slice]) -> Plan:
    """How to copy the source's fields into the row (`fields`: Row field -> source field), as
    (row slice, source slice) pairs; runs contiguous in both are merged into one pair."""
    pairs: list[tuple[slice, slice]] = []
    for row_field, src_field in sorted(fields.items(), key=lambda kv: source_slice(source, kv[1]).start):
        src, dst = source_slice(source, src_field), at[row_field]
        if dst.stop - dst.start != src.stop - src.start:
            raise ValueError(f"{row_field} takes {dst.stop - dst.start} columns, {src_field} has "
                             f"{src.stop - src.start} values")
        if pairs and pairs[-1][0].stop == dst.start and pairs[-1][1].stop == src.start:
            d, s = pairs.pop()
            dst, src = slice(d.start, dst.stop), slice(s.start, src.stop)
        pairs.append((dst, src))
    return tuple(pairs)


class Cycle:
    def __init__(self, cfg: RigConfig, estimator: LoopEstimator, controller: LoopController,
                 supervisor: Supervisor, truth: Truth | None = None) -> None:
        self.period = cfg.timing.period
        self.n = n = cfg.n_joints
        self.estimator = estimator
        self.controller = controller
        self.supervisor = supervisor
        self.truth = truth
        self._t_prev: float | None = None
        self._max_gap = float(getattr(estimator, "max_gap", math.inf))  # beyond it: loop_stalled
        self._watchdog_s = min(j.motor.watchdog_s for j in cfg.joints)
        self._zero = (0.0,) * n  # also q̇ at activation
        # A model-based estimator predicts with the torque the drives held since the last sample: the
        # command this cycle sent the cycle before (zero before the first, and whenever none was sent).
        self._uses_torque = bool(getattr(estimator, "uses_torque", False))
        self._tau_held: tuple[float, ...] = self._zero
        self._estimate = estimator.update_values
        self._control = controller.update_values
        self._law_tau = source_slice(CONTROL_VALUES, "tau")
        self._law_qd = source_slice(CONTROL_VALUES, "qd")
        # Where each piece goes in the flat row: all of it from row.layout, i.e. FIELDS.
        at = self._at = rowmod.layout(n)
        width = at[rowmod.LOOP_FIELDS[-1]].stop
        blank = [NAN] * width  # what a cycle does not write is NaN (no truth, no estimate) ...
        for name in (*rowmod.LOOP_FIELDS, "phase"):  # ... but the runner's own fields, 0 until set (phase
            blank[at[name]] = [0.0] * rowmod.width(name, n)  # 0: the experiment; the approach sets its own)
        self._blank = blank
        self._control_plan = copy_plan(CONTROL_VALUES, _CONTROL, at)
        self._truth_plan = copy_plan(truth.layout, _TRUTH, at) if truth is not None else ()
        self._truth_values = truth.values if truth is not None else None
        # The drives' NodeStatus fields, field by field across the drives (the row's per-joint order): each
        # run of fields that is contiguous in the row is one list, made by one comprehension.
        by_field = [(name, n) for name in NodeStatus._fields]
        self._node_plan = tuple((dst, range(src.start // n, src.stop // n))
                                for dst, src in copy_plan(by_field, _NODES, at))
        self._i = tuple(at[name].start for name in (
            "cycle", "t", "wrench_valid", "heartbeat_age_daq", "bus_errors", "missing", "stale"))
        self._q, self._dq, self._tau, self._wrench = at["q"], at["dq"], at["tau"], at["wrench"]

    def step(self, state: RigState) -> Row:
        """This cycle's record row (its tau the command); raises SafetyTrip when a check trips."""
        return rowmod.from_values(self.values(state)[0], self.n)

    def values(self, state: RigState) -> tuple[list[float], Floats]:
        """This cycle's record row as flat floats and the command to send; raises SafetyTrip."""
        sup = self.supervisor
        q, wrench = floats(state.q), floats(state.wrench)
        flat = self._blank.copy()
        if all(map(math.isfinite, q + wrench)):
            t = state.t
            # The estimator and the controller take the state's own arrays: the kernel reads them as
            # cheaply as a list, and the Python reference (numpy inside) would convert a list each call.
            q_in, wrench_in = state.q, state.wrench
            if self._t_prev is None:
                self.estimator.reset(q_in, t)
                dq = self._zero  # as at activation
                dt = self.period
            else:
                dt = t - self._t_prev
                if dt > self._max_gap:  # the estimator would refuse the gap: say what it was
                    raise SafetyTrip(stalled(state, dt, self._max_gap, self._watchdog_s))
                dq = (self._estimate(q_in, t, self._tau_held) if self._uses_torque
                      else self._estimate(q_in, t))
            self._t_prev = t
            trip = sup.check_state(state, dq)
            if trip is not None:  # a state that trips never reaches the controller
                raise SafetyTrip(trip)
            out = self._control(t, q_in, dq, wrench_in, dt)
            tau = sup.check_command(state, out[self._law_tau], out[self._law_qd])  # clamped, or the trip
            if type(tau) is Trip:  # nothing of it is sent
                raise SafetyTrip(tau)
            if self._uses_torque:
                self._tau_held = tau
            flat[self._dq] = dq
            for dst, src in self._control_plan:
                flat[dst] = out[src]
        else:
            # No finite reading (a frame missing since activation, or a value that is not finite):
            # nothing to estimate or control (those columns stay NaN). The checks still run: the frame
            # checks count the misses, and state_not_finite the cycles with a non-finite state, and trip.
            trip = sup.check_state(state)
            if trip is not None:
                raise SafetyTrip(trip)
            tau = self._zero
            self._tau_held = self._zero
        flat[self._tau] = tau
        flat[self._q] = q
        flat[self._wrench] = wrench
        if self._truth_values is not None:
            true = self._truth_values()
            for dst, src in self._truth_plan:
                flat[dst] = true[src]
        nodes = state.nodes
        drives = nodes[:self.n]
        for dst, fields in self._node_plan:
            flat[dst] = [float(d[i]) for i in fields for d in drives]
        i_cycle, i_t, i_valid, i_daq, i_errors, i_missing, i_stale = self._i
        flat[i_cycle] = float(state.cycle)
        flat[i_t] = state.t
        flat[i_valid] = float(state.wrench_valid)
        flat[i_daq] = nodes[-1].heartbeat_age
        flat[i_errors] = float(state.totals.bus_errors)
        flat[i_missing] = float(len(state.missing))
        flat[i_stale] = float(len(state.stale))
        return flat, tau
