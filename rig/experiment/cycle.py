"""One control cycle after the state is in: estimate q̇, supervise, control; the row that records it.

`Cycle.step(state)` is the whole host computation of a cycle except the bus: it returns the Row whose
`tau` is what the rig must send (clamped by the supervisor), or raises SafetyTrip, in which case
nothing of that cycle is sent. It holds no I/O, so it can be driven by a test with hand-made states.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from rig.config import RigConfig
from rig.hal.state import RigState
from rig.safety import SafetyTrip, Supervisor

from .row import NAN, Row

Truth = Callable[[], Any]  # the simulated plant's true state now (a PlantState), or None on the rig


class Cycle:
    def __init__(self, cfg: RigConfig, estimator: Any, controller: Any, supervisor: Supervisor,
                 truth: Truth | None = None) -> None:
        self.period = cfg.timing.period
        self.n = n = cfg.n_joints
        self.estimator = estimator
        self.controller = controller
        self.supervisor = supervisor
        self.truth = truth
        self._t_prev: float | None = None
        self._nan_n = (NAN,) * n
        self._nan2 = (NAN, NAN)
        self._nan6 = (NAN,) * 6
        self._zero = (0.0,) * n
        self._at_rest = np.zeros(n)
        # A model-based estimator predicts with the torque the drives held since the last sample: the
        # command this cycle sent the cycle before (zero before the first, and whenever none was sent).
        self._uses_torque = bool(getattr(estimator, "uses_torque", False))
        self._tau_held = np.zeros(n)

    def step(self, state: RigState) -> Row:
        """This cycle's command and record row; raises SafetyTrip when a check trips."""
        sup = self.supervisor
        q, wrench = state.q, state.wrench
        if all(map(math.isfinite, q.tolist() + wrench.tolist())):
            if self._t_prev is None:
                self.estimator.reset(q, state.t)
                dq = self._at_rest  # as at activation
                dt = self.period
            else:
                dq = (self.estimator.update(q, state.t, self._tau_held) if self._uses_torque
                      else self.estimator.update(q, state.t))
                dt = state.t - self._t_prev
            self._t_prev = state.t
            trip = sup.check_state(state, dq)
            if trip is not None:  # a state that trips never reaches the controller
                raise SafetyTrip(trip)
            out = self.controller.update(state.t, q, dq, wrench, dt)
            trip = sup.check_command(state, out.tau, out.qd)
            if trip is not None:  # nothing of it is sent
                raise SafetyTrip(trip)
            tau = sup.tau  # clamped to safety.torque_limits
            if self._uses_torque:
                self._tau_held = np.array(tau)
            ctl = (tuple(dq.tolist()), tuple(out.qd.tolist()), tuple(out.dqd.tolist()), out.x1, out.x2,
                   tuple(out.lam.tolist()), tuple(out.lambda_c.tolist()), out.theta_norm)
        else:
            # No finite reading (a frame missing since activation, or a value that is not finite):
            # nothing to estimate or control. The checks still run: the frame checks count the misses,
            # and state_not_finite the cycles with a non-finite state, and trip.
            trip = sup.check_state(state)
            if trip is not None:
                raise SafetyTrip(trip)
            tau = self._zero
            self._tau_held = self._at_rest
            nn, n2 = self._nan_n, self._nan2
            ctl = (nn, nn, nn, NAN, NAN, n2, n2, NAN)
        return self._row(state, tau, ctl)

    def _row(self, state: RigState, tau: tuple[float, ...], ctl: tuple) -> Row:
        dq, qd, dqd, x1, x2, lam, lam_c, theta = ctl
        truth = self.truth() if self.truth is not None else None
        if truth is None:
            tau_d = q_true = dq_true = self._nan_n
            lam_true, wrench_true = self._nan2, self._nan6
        else:
            tau_d, q_true, dq_true = (tuple(truth.tau_d.tolist()), tuple(truth.q.tolist()),
                                      tuple(truth.dq.tolist()))
            lam_true, wrench_true = tuple(truth.lam.tolist()), tuple(truth.wrench.tolist())
        nodes = state.nodes
        drives = nodes[:self.n]
        return Row(
            float(state.cycle), state.t, tuple(state.q.tolist()), dq, qd, dqd, x1, x2, tau,
            tau_d, q_true, dq_true, lam, lam_c, lam_true, tuple(state.wrench.tolist()), wrench_true,
            float(state.wrench_valid), theta,
            tuple([float(d.enabled) for d in drives]), tuple([float(d.brake) for d in drives]),
            tuple([float(d.fault) for d in drives]), tuple([float(d.watchdog) for d in drives]),
            tuple([d.heartbeat_age for d in drives]), nodes[-1].heartbeat_age,
            float(state.totals.bus_errors), float(len(state.missing)), float(len(state.stale)),
            0.0, 0.0, 0.0,
        )
