"""A healthy RigState of the default config, with any field overridden: the supervisor's input, no bus.

`both(cfg)`: two supervisors fed the same calls, the compiled screen's and the Python checks alone, compared
after each call: what it returned (the Trip, every field) or raised, `tau`, `clamps` and every counter the
checks keep, by repr, which tells True from 1, -0.0 from 0.0 and an int from a float, and NaN equals NaN.
"""

from __future__ import annotations

import numpy as np
import pytest

from firmware_protocol import cores
from rig.hal.state import FrameCounts, NodeStatus, RigState
from rig.loading import load_config
from rig.safety import Supervisor, Trip
from rig.safety.counters import Counters


@pytest.fixture(scope="session")
def cfg():
    return load_config()


@pytest.fixture(scope="session")
def make_state(cfg):
    n = cfg.n_joints
    period = cfg.timing.period
    names = [(j.name, j.node_id) for j in cfg.joints] + [("daq", cfg.sensor.node_id)]

    def make(cycle: int = 0, nodes: dict | None = None, **fields) -> RigState:
        statuses = []
        for name, node_id in names:
            status = NodeStatus(name=name, node_id=node_id, state=2, enabled=True, brake=False, fault=False,
                                watchdog=False, heartbeat_age=0.01, last_fault=None)
            if nodes and name in nodes:
                status = status._replace(**nodes[name])
            statuses.append(status)
        base = dict(
            cycle=cycle, t=cycle * period, counter=cycle % 16, q=np.full(n, 0.1), counts=np.zeros(n),
            daq_counts=(np.arange(6) * 100 + cycle % 7).astype(np.int64),  # a live ADC: noise moves it
            forces=np.zeros(6), wrench=np.zeros(6),
            wrench_valid=True, saturated=np.zeros(6, dtype=bool), nodes=tuple(statuses), missing=(),
            stale=(), faults=(), totals=FrameCounts(), overruns=0,
        )
        base.update(fields)
        return RigState(**base)

    return make


# every counter but the q and wrench floats cached per state (the screen's state path converts none)
COUNTERS = tuple(name for name in Counters.__slots__ if not name.startswith("seen"))


def counters(sup: Supervisor) -> dict[str, str]:
    return {"tripped": repr(sup.tripped), **{name: repr(getattr(sup.counters, name)) for name in COUNTERS}}


class Both:
    def __init__(self, cfg) -> None:
        if not cores.built("safety"):
            pytest.skip(f"the compiled screen is not built: {cores.automatic('safety')}")
        self.screened = Supervisor(cfg, core="compiled")
        self.python = Supervisor(cfg, core="python")
        assert self.screened.core == "compiled" and self.python.core.startswith("python")
        self.calls = 0

    def cleared(self) -> tuple[int, int]:
        """(state checks, command checks) the screen has cleared so far."""
        s = self.screened._screen
        return s.cleared_states, s.cleared_commands

    def _call(self, method: str, *args):
        seen = []
        for sup in (self.screened, self.python):
            try:
                result = getattr(sup, method)(*args)
                got = ("returned", repr(result))
            except Exception as exc:  # the same error from both (a vector of the wrong length)
                result, got = exc, ("raised", f"{type(exc).__name__}: {exc}")
            seen.append((got, counters(sup), result))
        (a, ca, _), (b, cb, result) = seen
        assert a == b, f"call {self.calls} ({method}): screened {a}, python {b}"
        assert ca == cb, f"call {self.calls} ({method}): " + ", ".join(
            f"{k}: screened {ca[k]} python {cb[k]}" for k in ca if ca[k] != cb[k])
        self.calls += 1
        return result

    def state(self, state, dq=None):
        """check_state on both: (the trip or None, whether the screen cleared it)."""
        before = self.cleared()[0]
        trip = self._call("check_state", state, dq)
        return trip, self.cleared()[0] == before + 1

    def command(self, state, tau, qd=None):
        """check_command on both: (the trip or None, whether the screen cleared it); the command it
        returned is compared with the rest."""
        before = self.cleared()[1]
        out = self._call("check_command", state, tau, qd)
        return out if isinstance(out, Trip) else None, self.cleared()[1] == before + 1

    def cycle(self, state, dq=None, qd=None, tau=None):
        """A loop cycle: check_state, then (if it passed) check_command. (trip, state cleared, command
        cleared) with None for a command check that did not run."""
        trip, state_cleared = self.state(state, dq)
        if trip is not None:
            return trip, state_cleared, None
        trip, command_cleared = self.command(state, tau, qd)
        return trip, state_cleared, command_cleared

    def request_estop(self, source: str) -> None:
        self.screened.request_estop(source)
        self.python.request_estop(source)


@pytest.fixture(scope="session")
def both():
    return Both
