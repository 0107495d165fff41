"""The session's sample source on a live rig (the lab's, or the simulated one: the HAL cannot tell).

The rig is activated sensor only: the DAQ is enabled, the drives stay disabled with their brakes on, and
no torque is ever sent. Nothing supervises the arm while the session waits on the operator, so it must
not be able to move.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import numpy as np

from rig.clock import Clock
from rig.config import RigConfig
from rig.hal import Rig
from rig.transport import open_transport

from .session import Reader


def hal_reader(rig: Rig) -> Reader:
    """One SYNC cycle per call: the DAQ's counts and flags, or None when a DAQ frame missed the cycle."""

    def read() -> tuple[np.ndarray, np.ndarray] | None:
        state = rig.cycle()
        if any("/DAQ_" in m for m in state.missing):
            return None
        return np.asarray(state.daq_counts), np.asarray(state.saturated)

    return read


@contextlib.contextmanager
def live_reader(cfg: RigConfig, clock: Clock | None = None) -> Iterator[Reader]:
    """Open the configured bus, configure the rig, activate it sensor only, and yield its reader; safe
    state on exit.

    The config's own sensor.calibration is left out: the session records raw counts, and the file it
    names may be the very one being replaced (or not exist yet).
    """
    sensor = cfg.sensor.model_copy(update={"calibration": None})
    cfg = cfg.model_copy(update={"sensor": sensor})
    with contextlib.ExitStack() as stack:
        transport = stack.enter_context(open_transport(cfg))
        rig = stack.enter_context(Rig(cfg, transport, clock=clock))
        rig.configure()
        rig.activate(drives=False)
        yield hal_reader(rig)
        rig.deactivate()
