"""The simulated rig behind a simulated SLCAN (LAWICEL) USB adapter on a pty.

A host in another process opens it with python-can's own `slcan` interface:
`can.Bus(interface="slcan", channel=<pty path>, sleep_after_open=0)`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from rig.config import RigConfig

from .base import Attachment
from .lawicel import LawicelAdapter
from .pty import PtyEndpoint

if TYPE_CHECKING:
    from sim_backend.simrig import SimRig


class SlcanAttachment(Attachment):
    kind = "slcan"

    def __init__(self, cfg: RigConfig, *, seed: int = 0, rig: SimRig | None = None) -> None:
        super().__init__(cfg, seed=seed, rig=rig)
        self.adapter = LawicelAdapter()
        self._pty: PtyEndpoint | None = None
        self._host_there = False  # a host had the pty open at the last poll
        self._hangups = 0  # the pty's hangup count at the last poll

    @property
    def path(self) -> str:
        if self._pty is None:
            raise RuntimeError("the SLCAN attachment is not started")
        return self._pty.path

    @property
    def dropped_bytes(self) -> int:
        return self._pty.dropped_bytes if self._pty is not None else 0

    def _open(self) -> None:
        self._pty = PtyEndpoint(record_end=b"\r")

    def _receive(self, timeout: float) -> list[tuple[int, bytes, bool, bool]]:
        assert self._pty is not None
        pty = self._pty
        pty.flush()
        chunk = pty.read(timeout)  # its poll also says whether a host is there: no syscall of its own
        connected, hangups = pty.present, pty.hangups
        # a host that opened the port, or one that closed and opened it again between two polls
        if connected and (not self._host_there or hangups != self._hangups):
            self.host_connected()  # a host opened the port: it meets a rig at power-up
        self._host_there, self._hangups = connected, hangups
        if not chunk:
            if self.adapter.is_open and not connected:
                self.adapter.is_open = False  # the host went away without C: closed, as if unplugged
            return []
        replies, frames = self.adapter.feed(chunk)
        if replies:
            self._pty.write(replies)  # the adapter acknowledges before the nodes answer, as on a real bus
        return [(f.arbitration_id, f.data, f.is_extended_id, f.is_remote_frame) for f in frames]

    def _transmit(self, frames: list[tuple[int, bytes]], now_s: float) -> None:
        assert self._pty is not None
        lines = [self.adapter.format_frame(frame_id, data, now_s) for frame_id, data in frames]
        out = b"".join(line for line in lines if line is not None)  # nothing goes out while closed
        if out:
            self._pty.write(out)

    def _close(self) -> None:
        if self._pty is not None:
            self._pty.close()

    def connection(self) -> dict[str, object]:
        return {
            "bus": {
                "kind": "can",
                "can": {
                    "interface": "slcan",
                    "channel": self.path,
                    "bitrate": self.cfg.bus.can.bitrate,
                    "options": {"sleep_after_open": 0},
                },
            }
        }
