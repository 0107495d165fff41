"""What every attachment shares: a SimRig behind a lock, one poll thread, a clean start and stop.

An attachment only moves frames between a medium (a python-can bus, a pty, a TCP socket) and the
SimRig; the nodes' behaviour lives in the SimRig, so every medium shows the same rig.
"""

from __future__ import annotations

import collections
import threading
import time
from collections.abc import Callable
from types import TracebackType
from typing import TYPE_CHECKING

from rig.config import RigConfig
from sim_backend.errors import SimError

from .loop import PollThread

EVENT_TIMEOUT_S = 2.0  # the thread polls at least every 20 ms: an event waits far less unless it is stuck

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
        self._own_rig = rig is None
        # False (a real rig): the plant, the nodes and their counts stay as the last host left them;
        # True: a rig made here is made anew for each new host (host_connected)
        self.fresh_per_host = False
        self.rig: SimRig = rig if rig is not None else SimRig(cfg, seed=seed)
        self._touched = False  # a host's frame has reached the rig since it was made
        self.hosts = 0  # hosts that connected (media with a notion of connection: ptys, TCP)
        self.lock = threading.Lock()  # held while the rig changes: read rig state under it
        self._thread = PollThread(f"sim {self.kind} attachment", self._poll_step)
        self._opened = False
        self.watchdog: WallWatchdog | None = None  # the wall-clock drive watchdog, when watch_wall_clock()
        self.plant_stops: list[str] = []  # each time a host drove the plant off the rule (_plant_stopped)
        self._q1_good = self.rig.plant.state_values[0]
        self._events: collections.deque = collections.deque()  # (event, done, failed): power cycle, place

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
        """A new host on the medium (rig sim-serve). As a real rig, the arm is where the last host left it
        and the drives count on; with fresh_per_host, a fresh plant and fresh nodes boot as at power-up
        instead, so a second client never inherits the first one's arm (moved, enabled, faulted).
        Nothing is made anew while no host has spoken to the rig yet, nor for a rig given from outside."""
        from sim_backend.simrig import SimRig

        self.hosts += 1
        if not (self.fresh_per_host and self._own_rig and self._touched):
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

    def power_cycle(self) -> None:
        """Switch the rig's power off and on (SimRig.power_cycle); its boot frames go out on the medium
        from the attachment's thread, the one that writes it. Returns once done."""
        def event() -> list[Frame]:
            return self.rig.power_cycle(time.monotonic())

        self._event(event)

    def place(self, where: str | float) -> None:
        """Move the arm by hand to a mark on the rule (SimRig.place). Returns once done."""
        def event() -> list[Frame]:
            self.rig.place(where)
            self._q1_good = self.rig.plant.state_values[0]
            return []

        self._event(event)

    def _event(self, event: Callable[[], list[Frame]]) -> None:
        if not self._thread.alive:  # not serving yet (or any more): nothing else writes the medium
            with self.lock:
                frames = event()
            if self._opened and frames:
                self._transmit(frames, time.monotonic())
            return
        done = threading.Event()
        failed: list[BaseException] = []
        self._events.append((event, done, failed))
        if not done.wait(EVENT_TIMEOUT_S):
            raise SimError(f"the {self.kind} attachment's thread did not take the event within "
                           f"{EVENT_TIMEOUT_S} s")
        if failed:
            raise failed[0]

    def _run_events(self) -> None:
        while self._events:
            event, done, failed = self._events.popleft()
            try:
                with self.lock:
                    frames = event()
                if frames:
                    self._transmit(frames, time.monotonic())
            except Exception as exc:  # handed to the caller, which waits for it
                failed.append(exc)
            finally:
                done.set()

    def _poll_step(self, timeout: float) -> None:
        if self._events:
            self._run_events()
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
