"""python-can interface `uarm-sim`: the simulated rig on an in-process bus, registered as a plugin.

    bus = can.Bus(interface="uarm-sim", channel="uarm")

A frame sent on the bus is handled by the simulated nodes at once, in the sender's thread, and their
answers are queued on every bus of the channel before send() returns: after send(SYNC) the cycle's
state frames are already there, in the order the code sends them (no thread hand-off, no scheduler in
the result). Other buses on the same channel hear every frame, as on a real bus (a listen-only logger,
`can.viewer`). A channel the composition point did not set up (`sim_backend.attach.inproc`) gets a
simulated rig of the default config when its first bus opens, so any python-can tool can open one.

The host's driver code does not change: it is python-can's API. Stock `virtual` is still there for what
needs it; this one skips what makes it slow: a deep copy per receiver (the nodes' answers are made
once per bus, a host's frame copied only for the other buses), a queue.Queue per bus (a deque here,
with a lock taken only when a reader waits) and BusABC.recv's loop (recv() is overridden).
"""

from __future__ import annotations

import collections
import threading
import time
from typing import TYPE_CHECKING, Any

import can

from rig.transport.message import copy_message, makers

from .errors import SimError

if TYPE_CHECKING:
    from .simrig import SimRig

INTERFACE = "uarm-sim"


class SimBusError(SimError, can.CanOperationError):
    """The simulated nodes failed; raised in the send that met it, and in every later one."""


class Channel:
    """One simulated bus: the rig's nodes and the host buses that joined it."""

    def __init__(self, name: str, rig: SimRig, lock: threading.Lock | None = None) -> None:
        self.name = name
        self.rig = rig
        self.lock = lock if lock is not None else threading.Lock()  # held while the rig changes
        self.buses: list[SimBus] = []
        self.failure: BaseException | None = None
        self._booted = False
        self.transient = False  # made by a bus for a channel nobody set up: gone with its last bus
        self._quiet_until = 0.0  # wall time before which the idle nodes send nothing of their own
        self._period = rig.heartbeat_period_s
        self._syncs_seen = 0  # the rig's SYNC count at the last idle(): a change means SYNCs flow
        self._burst = makers().burst  # the answers' can.Messages, made in C when rig._chal is built

    def join(self, bus: SimBus) -> None:
        """A bus joins; the first one powers the nodes up (their boot heartbeats are its first frames)."""
        with self.lock:
            self.buses.append(bus)
            if not self._booted:
                self._booted = True
                now = time.monotonic()
                self._quiet_until = now + self._period
                self._syncs_seen = self.rig.syncs
                self._deliver(self.rig.boot(now))

    def leave(self, bus: SimBus) -> None:
        with self.lock:
            if bus in self.buses:
                self.buses.remove(bus)
            empty = not self.buses
        if empty and self.transient:
            unregister(self)

    def transmit(self, sender: SimBus, msg: can.Message) -> None:
        """A host's frame: the other buses hear it, the nodes handle it, their answers reach every bus."""
        with self.lock:
            if self.failure is None:
                if len(self.buses) > 1:
                    self._share(sender, msg)
                if msg.is_error_frame:
                    return
                try:
                    if msg.is_extended_id or msg.is_remote_frame:
                        out = self.rig.handle(msg.arbitration_id, bytes(msg.data),
                                              is_extended=msg.is_extended_id, is_remote=msg.is_remote_frame)
                    else:  # the common frame: positional, no keyword matching
                        out = self.rig.handle(msg.arbitration_id, bytes(msg.data))
                except Exception as exc:  # kept: this send and every later one fail with it
                    self.failure = exc
                else:
                    if out:
                        self._deliver(out)
                    return
        raise SimBusError(f"simulated rig on {INTERFACE} channel {self.name!r} failed: "
                          f"{type(self.failure).__name__}: {self.failure}") from self.failure

    def idle(self) -> float:
        """Send the idle heartbeats that are due; return the wall time at which the next one may be.

        SYNCs handled since the last call put the quiet time a period ahead (a SYNC-driven rig sends no
        idle heartbeats). That is noticed here, when a receiver finds nothing queued, rather than in
        every transmit of the host's lockstep loop."""
        now = time.monotonic()
        with self.lock:
            if self.failure is None:
                syncs = self.rig.syncs
                if syncs != self._syncs_seen:
                    self._syncs_seen = syncs
                    self._quiet_until = now + self._period
                elif now >= self._quiet_until:
                    out = self.rig.idle(now)
                    if out:
                        self._deliver(out)
                        self._quiet_until = now + self._period
            return self._quiet_until

    def _share(self, sender: SimBus, msg: can.Message) -> None:
        """Every other bus gets a copy of its own, stamped now, as a receiver on a real bus would."""
        stamp = time.time()
        for bus in self.buses:
            if bus is not sender:
                bus._queue.append(copy_message(msg, stamp, bus.channel_info, True))
                if bus._waiting:
                    bus._wake()

    def _deliver(self, frames: list[tuple[int, bytes]]) -> None:
        """The nodes' answers, as can.Messages of each bus's own, queued in the order sent."""
        stamp = time.time()
        for bus in self.buses:
            channel = bus.channel_info
            bus._queue.extend(self._burst(frames, stamp, channel))
            if bus._waiting:
                bus._wake()


_channels: dict[str, Channel] = {}
_channels_lock = threading.Lock()


def register(channel: Channel) -> None:
    """Put a simulated rig on a channel name (the composition point does this before the host opens)."""
    with _channels_lock:
        if channel.name in _channels:
            raise SimError(f"{INTERFACE} channel {channel.name!r} already has a simulated rig")
        _channels[channel.name] = channel


def unregister(channel: Channel) -> None:
    with _channels_lock:
        if _channels.get(channel.name) is channel:
            del _channels[channel.name]


def _default_channel(name: str, config: Any, seed: int) -> Channel:
    """A rig for a channel nobody set up: the default config (or the `config` path given as an option)."""
    from rig.loading import load_config

    from .simrig import SimRig

    cfg = load_config(config) if config is not None else load_config()
    channel = Channel(name, SimRig(cfg, seed=seed))
    channel.transient = True
    return channel


class SimBus(can.BusABC):
    """A python-can bus on a simulated rig's channel. Options: `config` (a YAML path), `seed` (int),
    both used only when the channel has no rig yet."""

    def __init__(self, channel: Any = "uarm", can_filters: Any = None, *, config: Any = None, seed: int = 0,
                 **kwargs: Any) -> None:
        name = str(channel if channel is not None else "uarm")
        self.channel_info = f"{INTERFACE}:{name}"
        self._queue: collections.deque[can.Message] = collections.deque()
        self._cond = threading.Condition(threading.Lock())
        self._waiting = 0  # threads waiting in recv(): only then does a sender notify
        with _channels_lock:
            ch = _channels.get(name)
            if ch is None:
                ch = _channels[name] = _default_channel(name, config, int(seed))
        self._channel = ch
        super().__init__(channel=name, can_filters=can_filters, **kwargs)
        ch.join(self)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if self._channel is None:
            raise can.CanOperationError(f"{self.channel_info}: the bus is shut down")
        self._channel.transmit(self, msg)

    def _wake(self) -> None:
        with self._cond:
            self._cond.notify_all()

    def recv(self, timeout: float | None = None) -> can.Message | None:
        """The next frame. Waits only while the idle nodes could still send one (no SYNC flowing):
        while a host drives the cycle, everything the nodes answer is queued by its own send.

        Overrides BusABC.recv (its filter loop and clock reads around _recv_internal): the filters are
        applied here, in software, as BusABC would."""
        queue = self._queue
        if queue and self._filters is None:  # the hot path: the answer is already here
            try:
                return queue.popleft()
            except IndexError:  # another thread reading this bus took it
                pass
        end = None if timeout is None else time.monotonic() + timeout
        while True:
            while queue:
                try:
                    msg = queue.popleft()
                except IndexError:
                    break
                if self._filters is None or self._matches_filters(msg):
                    return msg
            ch = self._channel
            if ch is None:
                return None
            due = ch.idle()
            if queue:
                continue
            now = time.monotonic()
            if end is not None and now >= end:
                return None
            wait = due - now if end is None else min(due - now, end - now)
            # A sender wakes us only while _waiting is set (it looks after queueing, we look at the
            # queue after setting it, both under the GIL), so the lockstep path takes no lock for it.
            with self._cond:
                self._waiting += 1
                try:
                    if not queue:
                        self._cond.wait(max(wait, 0.0))
                finally:
                    self._waiting -= 1

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        return self.recv(timeout), True

    def shutdown(self) -> None:
        if self._channel is not None:
            self._channel.leave(self)
            self._channel = None
            self._wake()  # a reader waiting in recv() (a Notifier's thread) returns None now
        super().shutdown()
