"""The simulated rig on python-can's in-process `virtual` bus: the test suite's and `rig run`'s default.

The host's side is python-can's unmodified `virtual` interface. The rig's side joins the channel with a
receive queue of its own kind: a frame put into it is handled at once, in the sender's thread, and the
replies are sent before that put returns. So a host's send(SYNC) returns with the cycle's state frames
already in its queue: no thread hand-off per frame (with the GIL those cost more than the nodes' work),
and the order of frames is fixed by the code, not the scheduler. A failure of the nodes is raised in that
send, as a SimError. A poll thread remains only for the wall-clock heartbeats sent while no SYNC flows;
both paths hold `lock`.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Iterator
from typing import TYPE_CHECKING

import can

from rig.config import RigConfig
from rig.transport.message import CheapCopyMessage
from sim_backend.errors import SimError

from .base import Attachment

if TYPE_CHECKING:
    from sim_backend.rig import SimRig


class VirtualAttachment(Attachment):
    """Joins the virtual channel cfg.bus.can.channel (or `channel`) as the four nodes of the rig."""

    kind = "virtual"

    def __init__(
        self, cfg: RigConfig, *, seed: int = 0, channel: str | None = None, rig: SimRig | None = None
    ) -> None:
        super().__init__(cfg, seed=seed, rig=rig)
        self.channel = channel if channel is not None else cfg.bus.can.channel
        self._bus: can.BusABC | None = None
        self._failure: BaseException | None = None

    def _open(self) -> None:
        try:
            self._bus = can.Bus(interface="virtual", channel=self.channel, receive_own_messages=False)
        except Exception as exc:  # python-can raises several types; name the bus in one message
            raise SimError(f"cannot open python-can virtual channel {self.channel!r}: {exc}") from exc
        # Stand in for the bus's receive queue on the channel (same list, same place).
        inline = _InlineQueue(self)
        peers = self._bus.channel
        peers[peers.index(self._bus.queue)] = inline
        self._bus.queue = inline

    def _receive(self, timeout: float) -> list[tuple[int, bytes, bool, bool]]:
        time.sleep(timeout)  # frames arrive through _InlineQueue.put; this thread only keeps idle time
        return []

    def _transmit(self, frames: list[tuple[int, bytes]], now_s: float) -> None:
        assert self._bus is not None
        stamp = time.time()
        for frame_id, data in frames:
            self._bus.send(CheapCopyMessage.frame(frame_id, data, timestamp=stamp))

    def _deliver(self, msg: can.Message) -> None:
        """One frame from another bus on the channel: handled now, its replies sent before returning.

        This runs in the sender's own thread, so a failure is raised right here: the host's send fails
        loudly (and every later one: the rig is gone). It is also kept for check() and stop().
        """
        if self._failure is None and not msg.is_error_frame:
            try:
                with self.lock:
                    out = self.rig.handle(msg.arbitration_id, bytes(msg.data),
                                          is_extended=msg.is_extended_id, is_remote=msg.is_remote_frame)
                if out:
                    self._transmit(out, time.monotonic())
            except Exception as exc:
                self._failure = exc
        if self._failure is not None:
            self.check()

    def check(self) -> None:
        super().check()
        if self._failure is not None:
            raise SimError(f"sim virtual attachment failed: {type(self._failure).__name__}: "
                           f"{self._failure}") from self._failure

    def stop(self) -> None:
        try:
            super().stop()
        finally:
            self.check()

    def _close(self) -> None:
        if self._bus is not None:
            self._bus.shutdown()
            self._bus = None

    def connection(self) -> dict[str, object]:
        return {"bus": {"kind": "can", "can": {"interface": "virtual", "channel": self.channel}}}


class _InlineQueue:
    """The part of queue.Queue that python-can's virtual bus uses, delivering straight to the rig."""

    def __init__(self, attachment: VirtualAttachment) -> None:
        self._attachment = attachment
        self._lock = threading.Lock()  # one frame at a time, whoever sends it

    def put(self, msg: can.Message, block: bool = True, timeout: float | None = None) -> None:
        with self._lock:
            self._attachment._deliver(msg)

    def get(self, block: bool = True, timeout: float | None = None) -> can.Message:
        raise SimError("the simulated rig's virtual bus has no receive queue to read")


@contextlib.contextmanager
def virtual_sim(cfg: RigConfig, *, seed: int = 0, channel: str | None = None) -> Iterator[VirtualAttachment]:
    """Run the simulated rig on the virtual bus for the duration of the `with` block.

    The yielded attachment exposes `.rig` (the SimRig: `.rig.plant.state` is the true plant) and `.lock`
    (hold it to read that state while the nodes run). A failure of the nodes is raised in the host's send
    that met it; that failure, or one of the heartbeat thread, is raised again on exit.
    """
    sim = VirtualAttachment(cfg, seed=seed, channel=channel)
    sim.start()
    try:
        yield sim
    finally:
        sim.stop()
