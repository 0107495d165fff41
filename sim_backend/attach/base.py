"""What every attachment shares: a SimRig behind a lock, one poll thread, a clean start and stop.

An attachment only moves frames between a medium (a python-can bus, a pty, a TCP socket) and the
SimRig; the nodes' behaviour lives in the SimRig, so every medium shows the same rig.
"""

from __future__ import annotations

import threading
import time
from types import TracebackType
from typing import TYPE_CHECKING

from rig.config import RigConfig
from sim_backend.errors import SimError

from .loop import PollThread

if TYPE_CHECKING:
    from sim_backend.simrig import Frame, SimRig

    from .watchdog import WallWatchdog


class Attachment:
    """Base of the attachments; a subclass opens its medium, moves bytes in `_poll` and closes it."""

    kind = "?"

    def __init__(self, cfg: RigConfig, *, seed: int = 0, rig: SimRig | None = None) -> None:
        from sim_backend.simrig import SimRig  # the core, imported here so attach/ modules stay light

        self.cfg = cfg
        self.seed = seed
        self._own_rig = rig is None  # a rig made here is made anew for each new host (host_connected)
        self.rig: SimRig = rig if rig is not None else SimRig(cfg, seed=seed)
        self._touched = False  # a host's frame has reached the rig since it was made
        self.hosts = 0  # hosts that connected (media with a notion of connection: ptys, TCP)
        self.lock = threading.Lock()  # held while the rig changes: read rig state under it
        self._thread = PollThread(f"sim {self.kind} attachment", self._poll_step)
        self._opened = False
        self.watchdog: WallWatchdog | None = None  # the wall-clock drive watchdog, when watch_wall_clock()
        self.plant_stops: list[str] = []  # each time a host drove the plant off the rule (_plant_stopped)
        self._q1_good = self.rig.plant.state_values[0]

    def watch_wall_clock(self) -> WallWatchdog:
        """Run the drives' watchdogs on the wall clock too, as hardware timers (rig sim-serve); call it first.

        Lockstep users leave it off: there the SYNC-counting watchdog alone keeps the run deterministic.
        """
        from .watchdog import WallWatchdog

        if self._opened:
            raise RuntimeError("watch_wall_clock() must come before start()")
        self.watchdog = WallWatchdog(self.rig)
        # input waited for at most half its period, and it looks at most every half period (watchdog.py)
        self._thread = PollThread(f"sim {self.kind} attachment", self._poll_step,
                                  poll_timeout=min(0.02, self.watchdog.poll_period / 2))
        return self.watchdog

    @property
    def plant(self):  # noqa: ANN201 - the ConstrainedPlant; typed loosely to keep this module light
        """The true plant behind the nodes (read `.plant.state` between cycles, or under `.lock`)."""
        return self.rig.plant

    # --- what a subclass provides ---------------------------------------------------------------
    def _open(self) -> None:
        raise NotImplementedError

    def _receive(self, timeout: float) -> list[tuple[int, bytes, bool, bool]]:
        """Frames from the host as (id, data, is_extended, is_remote), waiting at most `timeout` s."""
        raise NotImplementedError

    def _transmit(self, frames: list[Frame], now_s: float) -> None:
        raise NotImplementedError

    def _close(self) -> None:
        raise NotImplementedError

    def connection(self) -> dict[str, object]:
        """How a host reaches this rig: the bus/serial keys to put in a rig config."""
        raise NotImplementedError

    # --- the shared loop ------------------------------------------------------------------------
    def host_connected(self) -> None:
        """A new host on the medium (rig sim-serve): a fresh plant and fresh nodes, booting as at power-up,
        so a second client never inherits the first one's arm (moved, enabled, brakes off, faulted).
        Nothing is made anew while no host has spoken to the rig yet, nor for a rig given from outside."""
        from sim_backend.simrig import SimRig

        self.hosts += 1
        if not (self._own_rig and self._touched):
            return
        with self.lock:
            self.rig = SimRig(self.cfg, seed=self.seed)
            self._q1_good = self.rig.plant.state_values[0]
            if self.watchdog is not None:
                from .watchdog import WallWatchdog

                self.watchdog = WallWatchdog(self.rig)
            self._touched = False
            now = time.monotonic()
            boot = self.rig.boot(now)
        self._transmit(boot, now)

    def _poll_step(self, timeout: float) -> None:
        received = self._receive(timeout)
        now = time.monotonic()
        out: list[Frame] = []
        if received:
            self._touched = True
        with self.lock:
            for frame_id, data, is_extended, is_remote in received:
                try:
                    out += self.rig.handle(frame_id, data, is_extended=is_extended, is_remote=is_remote)
                except SimError as exc:
                    from sim_backend.plant import PlantError

                    if not isinstance(exc, PlantError):
                        raise
                    out += self._plant_stopped(exc)
            if received:
                self._q1_good = self.rig.plant.state_values[0]  # where the arm goes back to, should it fail
        # The answers leave before the idle heartbeats and the wall-clock watchdog's look (once a
        # millisecond): the host waits for them, the rest can wait for this write. The frames on the
        # wire come in the same order as from one write.
        if out:
            self._transmit(out, now)
        with self.lock:
            later = self.rig.idle(now)
            if self.watchdog is not None:
                later = later + self.watchdog.poll(now)
        if later:
            self._transmit(later, now)

    def _plant_stopped(self, exc: Exception) -> list[Frame]:
        """A host drove the arm off the rule (the plant cannot follow it there): what the real rig does
        against its end stop. Every drive faults (overcurrent: the motor stalls against the stop), which
        zeroes its torque, puts its brake on and disables it; the arm is held where it last was on the rule;
        the rig goes on serving. The event is kept in plant_stops for rig sim-serve to print."""
        from firmware_protocol.codec import FaultCode

        self.plant_stops.append(str(exc))
        rig = self.rig
        rig.plant.reset(q1=self._q1_good, dq1=0.0, t=rig.plant.t)  # held still, its clock running on
        out: list[Frame] = []
        for joint in rig.joints:
            out += rig.trip(joint, FaultCode.OVERCURRENT)
        return out

    def start(self) -> None:
        self._open()
        self._opened = True
        try:
            with self.lock:
                boot = self.rig.boot(time.monotonic())
            self._transmit(boot, time.monotonic())
            self._thread.start()
        except BaseException:
            self._opened = False
            self._close()
            raise

    def check(self) -> None:
        """Raise now if the attachment's thread has failed."""
        self._thread.check()

    def stop(self) -> None:
        """Stop the thread, close the medium, and raise what the thread failed with, if anything."""
        try:
            if self._thread.alive or self._opened:
                self._thread.stop()
        finally:
            if self._opened:
                self._opened = False
                self._close()

    def __enter__(self) -> Attachment:
        self.start()
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.stop()
