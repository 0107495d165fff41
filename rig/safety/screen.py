"""The compiled all-clear screen in front of the supervisor's Python checks, and which one runs.

The Python Supervisor is the one implementation of every check, every counter and every trip message. The
optional extension rig._csafety (rig/csrc/safety.c, built with the other cores) only recognises the cycle
where nothing is wrong: no e-stop, fault or record of one, every node healthy and heard from in time, no
frame missing and no run of misses or late cycles in progress, everything finite and every limit met with
room to spare (a frozen channel far from its count). Then it makes the counter updates the Python code
would make on that path (and the torque clamp, counted) and the Python checks are skipped; on any doubt
it touches nothing and the Python checks run as they would without it. So a trip always comes from the
Python code; tests/safety/test_screen.py feeds both the same sequences and requires the same trips, torques
and counters, cycle by cycle. firmware_protocol.cores chooses (component "safety"),
as for every core; `Supervisor(core=...)` asks for one explicitly.
"""

from __future__ import annotations

from collections import deque
from types import ModuleType

import numpy as np

from firmware_protocol import cores
from rig.errors import RigError
from rig.hal.state import NodeStatus, RigState

from .counters import Counters
from .limits import Limits


def module(core: str = "auto") -> ModuleType | None:
    """rig._csafety for `core` ("auto", "compiled", "python"), or None; "compiled" is an error when it is
    not built."""
    return cores.choose("safety", core, RigError)


def make_screen(counters: Counters, lim: Limits, core: str = "auto",
                declined: str | None = None) -> tuple[object | None, str]:
    """(a rig._csafety.Screen over `counters` and the limits, "compiled"), or (None, "python (why)").
    `declined`: why the caller's checks are not the ones the screen mirrors (a subclass's), or None."""
    mod = module(core)
    if mod is None:
        return None, cores.ran("safety", "python")  # "python (why)"
    n = len(lim.joint_names)
    if declined is None and n > mod.MAX_JOINTS:
        declined = f"{n} joints (it models {mod.MAX_JOINTS})"
    if declined is not None:
        if core == "compiled":
            raise RigError(f"the compiled safety screen declines: {declined}")
        return None, f"python (the compiled screen declines: {declined})"
    m, window = lim.overrun_window
    screen = mod.Screen(
        counters, RigState, NodeStatus, np.ndarray, deque,
        (np.dtype(np.float64), np.dtype(np.int64), np.dtype(np.bool_)),
        tuple(NodeStatus._fields.index(name) for name in ("fault", "watchdog", "heartbeat_age")),
        lim.q_low.tolist(), lim.q_high.tolist(), lim.dq_max.tolist(), lim.tau_max.tolist(),
        lim.wrench_max.tolist(), lim.fx_max, lim.mz_max, lim.tracking_max, lim.heartbeat_timeout,
        lim.overrun_cycles, (m, window), lim.frozen_cycles or 0)  # frozen_cycles >= 2: 0 is "off"
    return screen, "compiled"
