"""A transport over a serial line (pyserial URL: device path, pty, loop://, socket://) carrying the
framed protocol of firmware_protocol.framing (COBS-delimited, CRC-16 checked).

The decoder resynchronises after garbage and drops frames whose CRC fails; its counters (crc_errors,
framing_errors, bytes_discarded) appear in `stats`. Every read is bounded by the caller's timeout.

A device node (a USB adapter, a pty) is opened by pyserial, which sets the line up, and then read and
written on its file descriptor directly: a receive is one `select` with a microsecond timeout and one
`read` of everything the driver holds, parsed into as many frames as came; a send is one `write`. Through
pyserial's own calls a 1 kHz cycle paid on every receive to re-apply the termios settings for each new
timeout, a `read(1)` + `in_waiting` + `read(n)` triple, and a `select` for writability after every write.
The same holds for a serial line carried over TCP (`socket://host:port`, a serial-to-Ethernet gateway),
whose socket also gets TCP_NODELAY: a frame is a few bytes and must leave at once. Other URL handlers
(loop://, rfc2217://) go through pyserial's calls.
"""

from __future__ import annotations

import errno
import os
import select
import socket
import time
from collections import deque

import serial

from firmware_protocol.errors import ProtocolError
from firmware_protocol.framing import CLASSIC_MAX_PAYLOAD, FrameDecoder, encode_frame
from rig.config.bus import SerialBusConfig
from rig.errors import BusLost, RigError

from .base import Frame, Transport
from .descriptor import write_all

READ_CHUNK = 4096  # bytes taken per read: a cycle's answers are ~60, a full pty buffer is 4 KiB


class SerialTransport(Transport):
    def __init__(
        self, port: serial.SerialBase, *, name: str, max_payload: int = CLASSIC_MAX_PAYLOAD,
        write_timeout: float = 0.1,
    ) -> None:
        super().__init__()
        self._port = port
        self.name = name
        self._max_payload = max_payload
        self._write_timeout = write_timeout
        self._decoder = FrameDecoder(max_payload)
        self._ready: deque[Frame] = deque()
        self._fd: int | None = _descriptor(port)
        self._socket_line = self._fd is not None and not isinstance(port, serial.Serial)
        self.reads = 0  # read calls that returned bytes (each may carry many frames)

    @classmethod
    def open(cls, cfg: SerialBusConfig, *, write_timeout: float = 0.1) -> SerialTransport:
        """Open the URL; a failure names it and says what pyserial reported."""
        try:
            port = serial.serial_for_url(
                cfg.url, baudrate=cfg.baudrate, timeout=0, write_timeout=write_timeout
            )
        except (serial.SerialException, OSError, ValueError) as exc:
            raise RigError(f"cannot open serial port {cfg.url!r}: {exc}") from exc
        return cls(port, name=f"serial:{cfg.url}", write_timeout=write_timeout)

    @property
    def direct(self) -> bool:
        """The port is read and written on its descriptor (a device node or pty), not through pyserial."""
        return self._fd is not None

    @property
    def framing_core(self) -> str:
        """'compiled' or 'python': who decodes the line's good packets (meta.yaml's cores: framing)."""
        return self._decoder.core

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
            wire = encode_frame(frame_id, data, self._max_payload)
        except ProtocolError as exc:
            raise RigError(f"{self.name}: cannot frame 0x{frame_id:03X}: {exc}") from exc
        try:
            if self._fd is not None:
                self._write_fd(wire)
            else:
                self._port.write(wire)
        except (serial.SerialException, OSError) as exc:  # SerialTimeoutException is a SerialException
            raise BusLost(f"{self.name}: sending frame 0x{frame_id:03X} failed: {exc}") from exc
        self._counts["sent"] += 1
        if self.tap is not None:
            self._tap(frame_id, data, rx=False)

    def _write_fd(self, wire: bytes) -> None:
        """All of `wire` on the descriptor, waiting for room at most the write timeout."""
        try:
            write_all(self._fd, wire, self._write_timeout)
        except TimeoutError:
            raise serial.SerialTimeoutException(
                f"write timeout: the port took no byte for {self._write_timeout} s") from None

    def recv(self, timeout: float) -> Frame | None:
        if self._ready:
            return self._ready.popleft()
        end = time.monotonic() + max(timeout, 0.0)
        read = self._read_fd if self._fd is not None else self._read_port
        while True:
            remaining = max(end - time.monotonic(), 0.0)
            try:
                chunk = read(remaining)
            except (serial.SerialException, OSError) as exc:
                raise BusLost(f"{self.name}: receiving failed: {exc}") from exc
            if chunk:
                self.reads += 1
                stamp = time.time()
                frames = self._decoder.feed(chunk)
                if frames:
                    self._counts["received"] += len(frames)
                    ready, tap = self._ready, self.tap
                    for frame_id, payload in frames:
                        if tap is not None:
                            self._tap(frame_id, payload, rx=True, timestamp=stamp)
                        ready.append(Frame(frame_id, payload, stamp))
                    return ready.popleft()
            if remaining <= 0.0:
                return None

    def _read_fd(self, timeout: float) -> bytes:
        """Everything the driver holds, waiting at most `timeout` s (select: microsecond resolution;
        poll and epoll would round a sub-millisecond wait up to a whole millisecond)."""
        data = self._take()  # often there already: no select needed
        if data == b"" and self._socket_line:  # a socket reads b"" only at end of file
            raise BusLost(f"{self.name}: the line was closed at the far end (end of file)")
        if not data and timeout > 0.0 and select.select([self._fd], [], [], timeout)[0]:
            data = self._take()
            if data == b"":  # ready, yet nothing to read: closed (a tty set up with VMIN 0 reads b""
                # when it simply has nothing, so only after select is b"" an end)
                raise BusLost(f"{self.name}: the port reports data but reads none: the line was closed "
                               "at the far end or the device unplugged")
        return data or b""

    def _take(self) -> bytes | None:
        """One non-blocking read: the bytes, b"" (a tty with nothing, or end of file), None (EAGAIN)."""
        try:
            return os.read(self._fd, READ_CHUNK)
        except BlockingIOError:
            return None
        except OSError as exc:
            if exc.errno == errno.EIO:  # a pty whose far end closed, a USB adapter unplugged
                raise BusLost(f"{self.name}: the line went away (EIO): the device was closed or "
                               "unplugged") from exc
            raise

    def _read_port(self, timeout: float) -> bytes:
        """Through pyserial (URL handlers): one byte or the timeout, then what else is waiting."""
        port = self._port
        if port.timeout != timeout:
            port.timeout = timeout
        chunk = port.read(1)  # returns as soon as one byte is there, or at the timeout
        if chunk:
            waiting = port.in_waiting
            if waiting:
                chunk += port.read(waiting)
        return chunk

    def _close(self) -> None:
        self._port.close()


def _descriptor(port: serial.SerialBase) -> int | None:
    """The non-blocking descriptor to read and write directly: a device node's (pyserial opens it
    O_NONBLOCK) or a socket:// line's (pyserial makes it non-blocking); None for other URL handlers."""
    if os.name != "posix":
        return None
    if isinstance(port, serial.Serial):
        return port.fd
    sock = getattr(port, "_socket", None)
    if isinstance(sock, socket.socket) and type(port).__module__.endswith("protocol_socket"):
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        return sock.fileno()
    return None
