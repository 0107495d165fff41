"""A transport over a serial line (pyserial URL: device path, pty, loop://, socket://) carrying the
framed protocol of firmware_protocol.framing (COBS-delimited, CRC-16 checked).

The decoder resynchronises after garbage and drops frames whose CRC fails; its counters (crc_errors,
framing_errors, bytes_discarded) appear in `stats`. Every read is bounded by the caller's timeout.
"""

from __future__ import annotations

import time
from collections import deque

import serial

from firmware_protocol.errors import ProtocolError
from firmware_protocol.framing import CLASSIC_MAX_PAYLOAD, FrameDecoder, encode_frame
from rig.config.bus import SerialBusConfig
from rig.errors import RigError

from .base import Frame, Transport


class SerialTransport(Transport):
    def __init__(self, port: serial.SerialBase, *, name: str, max_payload: int = CLASSIC_MAX_PAYLOAD) -> None:
        super().__init__()
        self._port = port
        self.name = name
        self._max_payload = max_payload
        self._decoder = FrameDecoder(max_payload)
        self._ready: deque[Frame] = deque()

    @classmethod
    def open(cls, cfg: SerialBusConfig, *, write_timeout: float = 0.1) -> SerialTransport:
        """Open the URL; a failure names it and says what pyserial reported."""
        try:
            port = serial.serial_for_url(
                cfg.url, baudrate=cfg.baudrate, timeout=0, write_timeout=write_timeout
            )
        except (serial.SerialException, OSError, ValueError) as exc:
            raise RigError(f"cannot open serial port {cfg.url!r}: {exc}") from exc
        return cls(port, name=f"serial:{cfg.url}")

    @property
    def stats(self) -> dict[str, int]:
        s = self._decoder.stats
        return {
            **self._counts,
            "crc_errors": s.crc_errors,
            "framing_errors": s.framing_errors,
            "bytes_discarded": s.bytes_discarded,
        }

    def send(self, frame_id: int, data: bytes) -> None:
        try:
            self._port.write(encode_frame(frame_id, data, self._max_payload))
        except ProtocolError as exc:
            raise RigError(f"{self.name}: cannot frame 0x{frame_id:03X}: {exc}") from exc
        except (serial.SerialException, OSError) as exc:  # SerialTimeoutException is a SerialException
            raise RigError(f"{self.name}: sending frame 0x{frame_id:03X} failed: {exc}") from exc
        self._count("sent")
        self._tap(frame_id, data, rx=False)

    def recv(self, timeout: float) -> Frame | None:
        if self._ready:
            return self._ready.popleft()
        end = time.monotonic() + max(timeout, 0.0)
        port = self._port
        while True:
            remaining = max(end - time.monotonic(), 0.0)
            if port.timeout != remaining:
                port.timeout = remaining
            try:
                chunk = port.read(1)  # returns as soon as one byte is there, or at the timeout
                if chunk:
                    waiting = port.in_waiting
                    if waiting:
                        chunk += port.read(waiting)
            except (serial.SerialException, OSError) as exc:
                raise RigError(f"{self.name}: receiving failed: {exc}") from exc
            if chunk:
                stamp = time.time()
                for frame_id, payload in self._decoder.feed(chunk):
                    self._count("received")
                    self._tap(frame_id, payload, rx=True, timestamp=stamp)
                    self._ready.append(Frame(frame_id, payload, stamp))
                if self._ready:
                    return self._ready.popleft()
            if remaining <= 0.0:
                return None

    def _close(self) -> None:
        self._port.close()
