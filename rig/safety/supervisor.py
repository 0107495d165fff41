"""The per-cycle safety supervisor: every check of CHECKS against its configured limit, in a fixed order.

`check_state()` runs once a cycle before the controller (a state that trips never reaches it) and returns
None or the first Trip; `check_command()` runs after it, before `Rig.write`, and returns the torque to send
(clamped to safety.torque_limits, each clamp counted) or the Trip. A Trip is latched: every later call
returns it (and `tau`, the last command, stays zero). It keeps no history but its Counters (counters.py)
and builds strings only on the path that trips. The arrays are 3 or 6 long, where one numpy call
costs more than comparing Python floats, so the checks compare lists of floats: a state's
q and wrench are converted once per state (both checks read them), and q-dot, qd and tau may be given as
numpy arrays or as sequences of floats (the loop passes the kernel's float tuples).
A NaN (a value never received, or a bad scale) fails every comparison, so the limit checks cannot see it:
the frame checks catch a missing input, and `state_not_finite` any run of non-finite q, q-dot or wrench
longer than safety.state_not_finite_cycles after the first complete cycle, whatever its cause.
`check_state` takes every state, finite or not (without dq when there is none to estimate), so that count
never skips a cycle.

A compiled screen (rig.safety.screen, rig/csrc/safety.c) may stand in front of the checks: it clears the
cycle where nothing is wrong, with this code's updates of the same Counters object, and hands every other
cycle to this code untouched, so every trip, message and counter rule is this file's. `core` says which
runs.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from rig.config import RigConfig
from rig.floats import floats
from rig.sensor.equations import WRENCH_AXES, WRENCH_UNITS

from .counters import Counters
from .limits import Limits
from .screen import make_screen
from .trip import Trip

if TYPE_CHECKING:
    from collections.abc import Sequence

    from rig.hal.state import RigState

    Vector = np.ndarray | Sequence[float]


def _items(x: np.ndarray | Sequence) -> list:
    """A vector of flags or codes as a list of Python bools or ints."""
    return x.tolist() if isinstance(x, np.ndarray) else list(x)


class Supervisor:
    def __init__(self, cfg: RigConfig, core: str = "auto") -> None:
        """`core`: "auto" (the compiled screen when built and UARM_PURE_PYTHON is not set), "compiled" or
        "python" (these checks alone); `self.core` says which runs."""
        self.limits = lim = Limits.from_config(cfg)
        if cfg.task.constraint is None:  # free space: no rule, no constraint force to check
            self.limits = lim = replace(lim, fx_max=math.inf, mz_max=math.inf)
        self._names = lim.joint_names
        self._q_low, self._q_high = lim.q_low.tolist(), lim.q_high.tolist()
        self._dq_max, self._tau_max = lim.dq_max.tolist(), lim.tau_max.tolist()
        self._w_max = lim.wrench_max.tolist()
        n = len(self._names)
        self._zero = (0.0,) * n
        self.counters = Counters(n)  # what carries over between cycles, shared with the compiled screen
        self.tripped: Trip | None = None
        self._axes = [f"{name} q" for name in self._names] + list(WRENCH_AXES) + [
            f"{name} dq" for name in self._names]
        # Until the first complete cycle, a frame that came late (a stale copy instead of this cycle's)
        # is start-up, not a blind loop, and is not counted; one that did not come at all is. With no
        # complete cycle within the heartbeat timeout of activation, the run trips all the same.
        self._startup_cycles = max(1, math.ceil(cfg.safety.heartbeat_timeout_s * cfg.timing.rate_hz))
        # The screen mirrors this class's checks, not a subclass's (which may have checks of its own).
        declined = None if type(self) is Supervisor else f"{type(self).__name__} is a subclass of Supervisor"
        self._screen, self.core = make_screen(self.counters, lim, core, declined)

    @property
    def tau(self) -> tuple[float, ...]:
        """The last command check_command returned (N·m): clamped, or zero once tripped."""
        return self.counters.tau

    @property
    def clamps(self) -> list[int]:
        """Commands clamped, per joint, since construction."""
        return self.counters.clamps

    def request_estop(self, source: str) -> None:
        """Operator e-stop: safe from a signal handler or another thread; the next check trips on it."""
        self.counters.operator = source

    def check_state(self, state: RigState, dq: Vector | None = None) -> Trip | None:
        """Before the controller runs: the nodes, the frames, the timing, finiteness, the joints, the sensor.

        Call it every cycle, also when q or the wrench is not finite (dq None then): a run of such cycles
        trips `state_not_finite`, and a state that is not finite must not reach the controller.
        """
        if self.tripped is None:
            screen = self._screen
            if screen is None or not screen.state(state, dq):  # the screen cleared it: nothing is wrong
                self._latch(self._state_checks(state, dq))
        return self.tripped

    def check_command(self, state: RigState, tau: Vector | None,
                      qd: Vector | None = None) -> tuple[float, ...] | Trip:
        """After it: its reference `qd` (rad, tracking) and its command `tau` -> the command to send
        (clamped; the last one again for tau None), or the Trip."""
        if self.tripped is None:
            screen = self._screen
            if screen is None or not screen.command(state, tau, qd):
                self._latch(self._command_checks(state, tau, qd))
        return self.tripped or self.counters.tau

    def check(self, state: RigState, dq: Vector | None = None, qd: Vector | None = None,
              tau: Vector | None = None) -> Trip | None:
        """check_state then check_command: every check of the cycle (the command is then in `tau`)."""
        trip = self.check_state(state, dq)
        if trip is not None:
            return trip
        out = self.check_command(state, tau, qd)
        return out if isinstance(out, Trip) else None

    def _latch(self, trip: Trip | None) -> None:
        if trip is not None:
            self.tripped = trip
            self.counters.tau = self._zero

    def _floats_of(self, state: RigState) -> tuple[list[float], list[float]]:
        """q and the wrench of `state` as floats, converted once per state (a RigState is immutable)."""
        c = self.counters
        if state is not c.seen:
            c.seen_q, c.seen_w = floats(state.q), floats(state.wrench)
            c.seen = state
        return c.seen_q, c.seen_w

    def _trip(self, state: RigState, check: str, reason: str, value: float | None,
              limit: float | None) -> Trip:
        return Trip(check, reason, value, limit, state.cycle, state.t)

    def _state_checks(self, state: RigState, dq: Vector | None) -> Trip | None:
        operator = self.counters.operator
        if operator is not None:
            return self._trip(state, "operator_estop", f"emergency stop by the operator ({operator})",
                              None, None)
        trip = self._nodes(state) or self._frames(state) or self._overrun(state)
        if trip is not None:
            return trip
        q, w = self._floats_of(state)
        rates = None if dq is None else floats(dq)
        values = q + w if rates is None else q + w + rates
        if all(map(math.isfinite, values)):  # each value: finite ones near 1e308 could sum to inf
            self.counters.not_finite = 0
        elif self.counters.started:  # before the first complete cycle NaN is "no reading yet" (_frames)
            trip = self._non_finite(state, values)  # counted; the checks below still run on the rest
            if trip is not None:
                return trip
        names = self._names
        for i, (v, lo, hi) in enumerate(zip(q, self._q_low, self._q_high, strict=True)):
            if v < lo or v > hi:
                side, limit = ("above", hi) if v > hi else ("below", lo)
                return self._trip(state, "joint_position",
                                  f"{names[i]} position {side} its limit (rad)", v, limit)
        if rates is not None:
            for i, (v, top) in enumerate(zip(rates, self._dq_max, strict=True)):
                if v > top or -v > top:
                    return self._trip(state, "joint_velocity",
                                      f"{names[i]} |dq| above its limit (rad/s)", abs(v), top)
        return self._wrench(state, w)

    def _non_finite(self, state: RigState, values: list[float]) -> Trip | None:
        """One more cycle not finite; the trip names the first value that is not."""
        c = self.counters
        c.not_finite += 1
        n = self.limits.state_not_finite_cycles
        if c.not_finite < n:
            return None
        i = next(i for i, v in enumerate(values) if not math.isfinite(v))
        return self._trip(state, "state_not_finite",
                          f"{self._axes[i]} is {values[i]!r}: not finite for {c.not_finite} consecutive "
                          "cycles (cycles)", float(c.not_finite), float(n))

    def _command_checks(self, state: RigState, tau: Vector | None, qd: Vector | None) -> Trip | None:
        if qd is not None:
            top = self.limits.tracking_max
            for i, (v, r) in enumerate(zip(self._floats_of(state)[0], floats(qd), strict=True)):
                if abs(v - r) > top:
                    return self._trip(state, "tracking_error",
                                      f"{self._names[i]} tracking error |q - qd| above its limit (rad)",
                                      abs(v - r), top)
        return None if tau is None else self._torque(state, tau)

    def _nodes(self, state: RigState) -> Trip | None:
        for e in state.estops:
            if e.asserted:
                source = getattr(e.source, "name", str(e.source)).lower()
                return self._trip(state, "estop_frame",
                                  f"{e.node} (node {e.node_id}) asserted ESTOP (source {source})",
                                  float(e.source), None)
        if state.faults:
            f = state.faults[0]
            return self._trip(state, "node_fault", f"FAULT frame: {f}", float(f.code), None)
        timeout = self.limits.heartbeat_timeout
        for node in state.nodes:
            if node.fault or node.watchdog:
                what = "tripped its watchdog" if node.watchdog else "reports a fault"
                return self._trip(state, "node_fault", f"{node.name} (node {node.node_id}) {what}",
                                  None, None)
            if node.heartbeat_age > timeout:
                return self._trip(state, "heartbeat_lost",
                                  f"no heartbeat from {node.name} (node {node.node_id}) in time (s)",
                                  node.heartbeat_age, timeout)
        return None

    def _frames(self, state: RigState) -> Trip | None:
        """Consecutive misses per frame name: one late frame is noise, a run of them is a blind loop.

        Only a frame missing for this cycle counts; a stale copy of another cycle is the HAL's to count
        (a late duplicate next to a fresh frame blinds nothing; a delayed frame is missing anyway).
        """
        missing = state.missing
        c = self.counters
        if not c.started:
            if not missing:
                c.started = True
            else:
                if state.cycle + 1 >= self._startup_cycles:
                    return self._trip(state, "frames_missing",
                                      f"no complete cycle within {self._startup_cycles} cycles of activation "
                                      f"({', '.join(missing)} missing)", float(state.cycle + 1),
                                      float(self._startup_cycles))
                # a node that answers, late (a stale copy came instead), is starting up, not silent
                missing = tuple(name for name in missing if name not in state.stale)
        if not c.missing and not missing:
            return None
        prev = c.missing
        now = {name: prev.get(name, 0) + 1 for name in missing}
        c.missing = now
        n = self.limits.missing_cycles
        for name, count in now.items():
            if count >= n:
                late = " (stale copies came instead)" if name in state.stale else ""
                return self._trip(state, "frames_missing",
                                  f"{name} missing for {count} consecutive cycles{late}",
                                  float(count), float(n))
        return None

    def _overrun(self, state: RigState) -> Trip | None:
        """A run of late cycles, or too many in a window: a loop late every other cycle has no run."""
        c = self.counters
        late = state.overruns > c.overruns_seen
        c.overruns_seen = state.overruns
        c.late = c.late + 1 if late else 0
        if c.late >= self.limits.overrun_cycles:
            return self._trip(state, "loop_overrun", f"{c.late} consecutive cycles began late",
                              float(c.late), float(self.limits.overrun_cycles))
        recent = c.late_cycles
        if late:
            recent.append(state.cycle)
        if recent:
            m, n = self.limits.overrun_window
            while recent and recent[0] <= state.cycle - n:
                recent.popleft()
            if len(recent) >= m:
                return self._trip(state, "loop_overrun", f"{len(recent)} of the last {n} cycles began late",
                                  float(len(recent)), float(m))
        return None

    def _torque(self, state: RigState, tau: Vector) -> Trip | None:
        values = floats(tau)
        out = []
        clamps = self.counters.clamps
        for i, (v, top) in enumerate(zip(values, self._tau_max, strict=True)):
            if not math.isfinite(v):
                return self._trip(state, "torque_command",
                                  f"{self._names[i]} torque command {v!r} is not finite; not sent", None, top)
            if v > top or v < -top:
                clamps[i] += 1
                v = top if v > 0 else -top
            out.append(v)
        self.counters.tau = tuple(out)
        return None

    def _wrench(self, state: RigState, w: list[float]) -> Trip | None:
        sat = _items(state.saturated)
        if True in sat:
            i = sat.index(True)
            return self._trip(state, "sensor_saturated", f"DAQ channel F{i + 1} saturated (channel)",
                              float(i + 1), None)
        if self.limits.frozen_cycles is not None and state.wrench_valid:
            trip = self._frozen(state)
            if trip is not None:
                return trip
        for i, (v, top) in enumerate(zip(w, self._w_max, strict=True)):
            if v > top or -v > top:
                return self._trip(state, "force_limit",
                                  f"|{WRENCH_AXES[i]}| beyond its force limit ({WRENCH_UNITS[i]})",
                                  abs(v), top)
        lim = self.limits
        if abs(w[0]) > lim.fx_max:  # lambda_1 of Section 7.1
            return self._trip(state, "constraint_force", "constraint force |Fx| beyond its limit (N)",
                              abs(w[0]), lim.fx_max)
        if abs(w[5]) > lim.mz_max:  # lambda_2
            return self._trip(state, "constraint_force", "constraint moment |Mz| beyond its limit (N·m)",
                              abs(w[5]), lim.mz_max)
        return None

    def _frozen(self, state: RigState) -> Trip | None:
        """A live channel's noise moves its code; the same code cycle after cycle is a stuck channel."""
        codes = _items(state.daq_counts)
        c = self.counters
        last, c.codes = c.codes, codes
        if not last:
            return None
        c.same = same = [s + 1 if k == p else 0 for s, k, p in zip(c.same, codes, last, strict=True)]
        n = self.limits.frozen_cycles
        longest = max(same)
        if longest + 1 >= n:
            i = same.index(longest)
            return self._trip(state, "sensor_frozen",
                              f"DAQ channel F{i + 1} stuck at code {codes[i]} (cycles)", float(same[i] + 1),
                              float(n))
        return None
