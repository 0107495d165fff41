"""The simulated rig on python-can's stock `virtual` bus, for what needs that interface itself.

The run's default is the in-process `uarm-sim` interface (attach/inproc.py), which hands every frame
to the nodes inside the host's send. This attachment is an ordinary python-can participant instead:
its poll thread receives the host's frames from a `virtual` bus of its own and sends the answers back,
as another process on a real bus would, so the frames cross threads and python-can's own copying.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator
from typing import TYPE_CHECKING

import can

from rig.config import RigConfig
from rig.transport.message import frame as message_frame
from sim_backend.errors import SimError

from .base import Attachment

if TYPE_CHECKING:
    from sim_backend.simrig import SimRig


class VirtualAttachment(Attachment):
    """Joins the virtual channel cfg.bus.can.channel (or `channel`) as the four nodes of the rig."""

    kind = "virtual"

    def __init__(
        self, cfg: RigConfig, *, seed: int = 0, channel: str | None = None, rig: SimRig | None = None
    ) -> None:
        super().__init__(cfg, seed=seed, rig=rig)
        self.channel = channel if channel is not None else cfg.bus.can.channel
        self._bus: can.BusABC | None = None

    def _open(self) -> None:
        try:
            self._bus = can.Bus(interface="virtual", channel=self.channel, receive_own_messages=False)
        except Exception as exc:  # python-can raises several types; name the bus in one message
            raise SimError(f"cannot open python-can virtual channel {self.channel!r}: {exc}") from exc

    def _receive(self, timeout: float) -> list[tuple[int, bytes, bool, bool]]:
        assert self._bus is not None
        out = []
        msg = self._bus.recv(timeout)
        while msg is not None:  # everything already queued, then back to the shared loop
            if not msg.is_error_frame:
                out.append((msg.arbitration_id, bytes(msg.data), msg.is_extended_id, msg.is_remote_frame))
            msg = self._bus.recv(0.0)
        return out

    def _transmit(self, frames: list[tuple[int, bytes]], now_s: float) -> None:
        assert self._bus is not None
        stamp = time.time()
        for frame_id, data in frames:
            self._bus.send(message_frame(frame_id, data, timestamp=stamp))

    def _close(self) -> None:
        if self._bus is not None:
            self._bus.shutdown()
            self._bus = None

    def connection(self) -> dict[str, object]:
        return {"bus": {"kind": "can", "can": {"interface": "virtual", "channel": self.channel}}}


@contextlib.contextmanager
def virtual_sim(cfg: RigConfig, *, seed: int = 0, channel: str | None = None) -> Iterator[VirtualAttachment]:
    """Run the simulated rig on the virtual bus for the duration of the `with` block.

    The yielded attachment exposes `.rig` (the SimRig: `.rig.plant.state` is the true plant) and `.lock`
    (hold it to read that state while the nodes run). A failure of the nodes' thread is raised on exit.
    """
    sim = VirtualAttachment(cfg, seed=seed, channel=channel)
    sim.start()
    try:
        yield sim
    finally:
        sim.stop()
