"""The simulated rig behind a serial line, speaking firmware_protocol.framing (COBS + CRC-16).

This is what a microcontroller gateway on a USB-serial cable would do: the host's serial transport
opens the pty path (`bus.kind: serial`, `bus.serial.url: /dev/pts/N`). With `line="tcp"` the same bytes
go over 127.0.0.1 instead, as a serial-to-Ethernet gateway carries them (`bus.serial.url:
socket://127.0.0.1:P`): no kernel worker thread between the two processes (tcpline.py says why that
matters at 1 kHz). Garbage and CRC failures from the host are dropped and counted by the framing decoder,
which resynchronises on the next delimiter. Every burst of answers (a SYNC's five) goes out in one write.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from firmware_protocol.framing import DELIMITER, FrameDecoder, FramingStats, encode_frames
from rig.config import RigConfig

from .base import Attachment
from .pty import PtyEndpoint
from .tcpline import TcpLineEndpoint

LINES = ("pty", "tcp")

if TYPE_CHECKING:
    from sim_backend.simrig import SimRig


class SerialAttachment(Attachment):
    kind = "serial"

    def __init__(
        self, cfg: RigConfig, *, seed: int = 0, rig: SimRig | None = None, line: str = "pty", port: int = 0,
    ) -> None:
        if line not in LINES:
            raise ValueError(f"serial attachment: line {line!r} is not one of {', '.join(LINES)}")
        super().__init__(cfg, seed=seed, rig=rig)
        self.line = line
        self._port = port  # tcp: the port on 127.0.0.1 (0: any free one)
        self._decoder = FrameDecoder()
        self._pty: PtyEndpoint | TcpLineEndpoint | None = None
        self._host_there = False  # a host had the pty open at the last poll
        self._hangups = 0  # the pty's hangup count at the last poll

    @property
    def path(self) -> str:
        if self._pty is None:
            raise RuntimeError("the serial attachment is not started")
        return self._pty.path

    @property
    def framing(self) -> FramingStats:
        """What the decoder dropped from the host: CRC and framing errors, bytes discarded."""
        return self._decoder.stats

    @property
    def dropped_bytes(self) -> int:
        return self._pty.dropped_bytes if self._pty is not None else 0

    def _open(self) -> None:
        if self.line == "tcp":
            self._pty = TcpLineEndpoint(record_end=DELIMITER, port=self._port)
        else:
            self._pty = PtyEndpoint(record_end=DELIMITER)

    def _receive(self, timeout: float) -> list[tuple[int, bytes, bool, bool]]:
        assert self._pty is not None
        pty = self._pty
        pty.flush()
        chunk = pty.read(timeout)  # its poll also says whether a host is there: no syscall of its own
        connected, hangups = pty.present, pty.hangups
        # a host that opened the port, or one that closed and opened it again between two polls
        if connected and (not self._host_there or hangups != self._hangups):
            self._decoder = FrameDecoder()  # nothing of the last host's half-sent frame
            self.host_connected()  # a host opened the port: it meets a rig at power-up
        self._host_there, self._hangups = connected, hangups
        return [(fid, payload, False, False) for fid, payload in self._decoder.feed(chunk)] if chunk else []

    def _transmit(self, frames: list[tuple[int, bytes]], now_s: float) -> None:
        assert self._pty is not None
        data = encode_frames(frames)
        if self.rig.faults is not None:  # cfg.faults of kind corrupt: bytes flipped on the line
            data = self.rig.faults.corrupt(self.rig.t, data)
        self._pty.write(data)

    def _close(self) -> None:
        if self._pty is not None:
            self._pty.close()

    def connection(self) -> dict[str, object]:
        serial = {"url": self.path, "baudrate": self.cfg.bus.serial.baudrate}
        return {"bus": {"kind": "serial", "serial": serial}}
