"""The compiled all-clear screen in front of the supervisor's Python checks, and which one runs.

The Python Supervisor is the one implementation of every check, every counter and every trip message. The
optional extension rig._csafety (rig/csrc/safety.c, built with the other cores) only recognises the cycle
where nothing is wrong: no e-stop, fault or record of one, every node healthy and heard from in time, no
frame missing and no run of misses or late cycles in progress, everything finite and every limit met with
room to spare (a frozen channel far from its count). Then it makes the counter updates the Python code
would make on that path (and the torque clamp, counted) and the Python checks are skipped; on any doubt
it touches nothing and the Python checks run as they would without it. So a trip always comes from the
Python code; tests/safety/test_screen.py feeds both the same sequences and requires the same trips, torques
and counters, cycle by cycle. UARM_PURE_PYTHON=1 forces the Python path alone, as for every core;
`Supervisor(core=...)` asks for one explicitly.
"""

from __future__ import annotations

from collections import deque
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

from rig.errors import RigError
from rig.hal.state import NodeStatus, RigState
from rig.kernel import description, select

if TYPE_CHECKING:
    from .supervisor import Supervisor

_IMPORT_ERROR: str | None = None

try:
    from rig import _csafety as _module
except ImportError as exc:  # not built (no compiler at install time): the Python checks run alone
    _module = None
    _IMPORT_ERROR = str(exc)


def built() -> bool:
    """rig._csafety was compiled and imports."""
    return _module is not None


def module(core: str = "auto") -> ModuleType | None:
    """rig._csafety for `core` ("auto", "compiled", "python"), or None; "compiled" is an error when it is
    not built."""
    return select(_module, _IMPORT_ERROR, "rig._csafety", core, RigError)


def describe() -> str:
    """One line for `rig --version` and meta.yaml's cores: whether the automatic choice screens."""
    return description(_module, _IMPORT_ERROR, "rig._csafety",
                       "clears the all-clear cycle; every trip from the Python checks")


def make_screen(supervisor: Supervisor, core: str = "auto") -> tuple[object | None, str]:
    """(a rig._csafety.Screen over `supervisor`'s counters, "compiled"), or (None, "python (why)")."""
    mod = module(core)
    if mod is None:
        return None, "python (asked for)" if core == "python" else describe()
    from .supervisor import Supervisor

    if type(supervisor) is not Supervisor:  # its checks may be its own: the screen mirrors Supervisor's only
        why = f"{type(supervisor).__name__} is a subclass of Supervisor"
        if core == "compiled":
            raise RigError(f"the compiled safety screen declines: {why}")
        return None, f"python (the compiled screen declines: {why})"
    lim = supervisor.limits
    n = len(lim.joint_names)
    if n > mod.MAX_JOINTS:
        if core == "compiled":
            raise RigError(f"the compiled safety screen declines {n} joints (it models {mod.MAX_JOINTS})")
        return None, f"python (the compiled screen declines {n} joints)"
    m, window = lim.overrun_window
    screen = mod.Screen(
        vars(supervisor), RigState, NodeStatus, np.ndarray, deque,
        (np.dtype(np.float64), np.dtype(np.int64), np.dtype(np.bool_)),
        tuple(NodeStatus._fields.index(name) for name in ("fault", "watchdog", "heartbeat_age")),
        lim.q_low.tolist(), lim.q_high.tolist(), lim.dq_max.tolist(), lim.tau_max.tolist(),
        lim.wrench_max.tolist(), lim.fx_max, lim.mz_max, lim.tracking_max, lim.heartbeat_timeout,
        lim.overrun_cycles, (m, window), lim.frozen_cycles or 0)  # frozen_cycles >= 2: 0 is "off"
    return screen, "compiled"
