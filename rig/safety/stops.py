"""Stops the supervisor cannot see, named as checks all the same, each saying what the drives did:

- loop_stalled: the host did not run (SIGSTOP, a debugger, a starved machine) for longer than the
  estimator can bridge. The cycle checks it before the estimator takes the sample (which would refuse
  the gap with an error that names no check).
- bus_lost: the bus stopped carrying frames (rig.errors.BusLost): the safe state cannot reach the drives,
  their own watchdogs brake and disable them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from rig.errors import BusLost
from rig.runlog import StopReason

from .trip import Trip

if TYPE_CHECKING:
    from rig.hal import RigState


def stalled(state: RigState, gap_s: float, max_gap_s: float, watchdog_s: float) -> Trip:
    """The loop_stalled trip of a cycle that came gap_s after the last one (more than max_gap_s)."""
    if gap_s >= watchdog_s:
        drives = (f"longer than the drives' watchdog_s ({watchdog_s:.3g} s): their watchdogs have braked and "
                  "disabled them")
    else:
        drives = f"shorter than the drives' watchdog_s ({watchdog_s:.3g} s): they held the last command"
    reason = (f"the loop stalled: {gap_s:.3g} s since the last cycle (the host was stopped or starved), "
              f"beyond the estimator's max_gap of {max_gap_s:.3g} s; {drives}")
    return Trip("loop_stalled", reason, gap_s, max_gap_s, state.cycle, state.t)


def bus_lost(exc: BusLost, watchdog_s: float, cycle: int | None, t: float | None) -> StopReason:
    """The stop of a run whose bus went away (the simulated rig's server killed, a cable pulled)."""
    reason = (f"the bus was lost: {exc}; the safe state cannot reach the drives: their watchdogs brake and "
              f"disable them {watchdog_s:.3g} s after the last command")
    return StopReason(False, reason, cycle=cycle, t=t, check=exc.check)
