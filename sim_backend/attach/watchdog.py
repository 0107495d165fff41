"""The drives' watchdog on the wall clock, for a simulated rig served to another process (`rig sim-serve`).

A real drive's watchdog is a hardware timer (docs/safety.md, rule 1): it brakes when no valid command came
for motor.watchdog_s of real time, whether SYNCs still flow or the host died. The SimRig's own watchdog
counts SYNC periods, simulated time, which keeps a lockstep run deterministic, but a host killed mid-run
sends no more SYNCs and that count stops with it. This one runs beside it in the attachment's poll
thread: at most every half `poll_period` it sees whether a drive applied a command since the last look (its
`applied` counter moved) and trips the drive that has gone watchdog_s without one, with the same FAULT
frames. A command is seen at the first look after it, so the time since it is never overestimated: the
watchdog can trip late by up to a look's spacing plus the attachment's wait for input (each half a
poll_period), never early.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from sim_backend.simrig import Frame, SimRig

POLLS_PER_WATCHDOG = 10  # looks within one watchdog_s: a trip comes at most about a tenth of it late


@dataclass(frozen=True)
class WallTrip:
    name: str
    node_id: int
    age_s: float  # wall time since its last valid command, when it tripped


class WallWatchdog:
    def __init__(self, rig: SimRig) -> None:
        self.rig = rig
        self._limits = [j.motor.watchdog_s for j in rig.cfg.joints]
        self._last: list[tuple[int, float] | None] = [None] * len(rig.joints)  # (applied count, since)
        self.trips: list[WallTrip] = []
        self._next = float("-inf")  # monotonic time of the next look

    @property
    def poll_period(self) -> float:
        """s between looks that keeps a trip within watchdog_s / POLLS_PER_WATCHDOG of its deadline."""
        return min(self._limits) / POLLS_PER_WATCHDOG

    def poll(self, now: float) -> list[Frame]:
        """Call under the attachment's lock, after the frames received are handled; the frames to send.

        Called on every poll of the attachment (twice a cycle at 1 kHz: the SYNC and the TORQUE_CMD), it
        looks at the drives at most every half poll_period: a look reads every drive's state from the
        compiled core, a share of a cycle's budget, and looking more often would not trip any sooner."""
        if now < self._next:
            return []
        self._next = now + self.poll_period / 2
        out: list[Frame] = []
        for i, joint in enumerate(self.rig.joints):
            applied = joint.counters.applied
            last = self._last[i]
            if not joint.drives or last is None or last[0] != applied:
                self._last[i] = (applied, now)  # not driving, or a command came: the timer starts again
                continue
            age = now - last[1]
            if age >= self._limits[i]:
                out += self.rig.watchdog_trip(joint, round(age / self.rig.period))
                self.trips.append(WallTrip(joint.name, joint.node_id, age))
                self._last[i] = None
        return out
