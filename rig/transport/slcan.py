"""python-can's `slcan` driver, reading what is waiting in one call: `can.Bus(interface="uarm-slcan", ...)`.

python-can 4.6.1's driver reads a LAWICEL line one byte per pyserial call, and when nothing is waiting
that one call blocks for the port's whole timeout (1 ms by default): a cycle's six answer lines cost ~150
calls, and the non-blocking poll before each answer cost a full 1 kHz period.
Upstream fixed it (python-can issue #2027, pull request #2028, merged February 2026) after 4.6.1;
this subclass replaces only `_read` and goes away once a python-can release carries that fix
(FIXED_IN). A device node (a USB adapter, a pty) is read on its non-blocking descriptor: one `read` of
everything the driver holds, one `select` with the caller's timeout when it holds nothing. Other URLs
read through pyserial, one byte or the timeout, then what else is waiting.
"""

from __future__ import annotations

import errno
import os
import select
import time
from typing import Any

import serial
from can import CanOperationError
from can.interfaces.slcan import slcanBus

from .descriptor import write_all

FIXED_IN = "the first python-can release after 4.6.1 (issue #2027, pull request #2028)"
READ_CHUNK = 4096  # a cycle's answers are ~140 bytes; a pty's buffer is 4 KiB
_TERMINATORS = (slcanBus._OK, slcanBus._ERROR)  # b"\r" ends a line (or acknowledges), b"\a" refuses


class SlcanBus(slcanBus):
    """The stock driver with one `_read`: lines are cut from a buffer filled a chunk at a time."""

    def __init__(self, channel: Any, *args: Any, **kwargs: Any) -> None:
        super().__init__(channel, *args, **kwargs)
        port = self.serialPortOrig
        # pyserial opens a device node O_NONBLOCK and leaves it so: its descriptor reads what is there
        self._fd: int | None = port.fd if os.name == "posix" and isinstance(port, serial.Serial) else None
        self.reads = 0  # read calls that returned bytes (each may carry many lines; the stock driver: one)

    def _line(self) -> str | None:
        """The first whole line in the buffer (its terminator included, as the stock driver returns it)."""
        buf = self._buffer
        ends = [i for i in (buf.find(t) for t in _TERMINATORS) if i >= 0]
        if not ends:
            return None
        end = min(ends) + 1
        line = buf[:end].decode()
        del buf[:end]
        return line

    def _read(self, timeout: float | None) -> str | None:
        line = self._line()
        if line is not None:  # a chunk carried several lines: no system call for the later ones
            return line
        end = None if timeout is None else time.monotonic() + timeout
        while True:
            remaining = None if end is None else max(end - time.monotonic(), 0.0)
            try:
                chunk = self._take(remaining) if self._fd is not None else self._take_port(remaining)
            except (OSError, serial.SerialException) as exc:
                raise CanOperationError(f"Could not read from serial device: {exc}") from exc
            if chunk:
                self.reads += 1
                self._buffer += chunk
                line = self._line()
                if line is not None:
                    return line
            if remaining is not None and remaining <= 0.0:
                return None

    def _take(self, timeout: float | None) -> bytes:
        """What the descriptor holds; if nothing, wait for it at most `timeout` s (None: for ever)."""
        fd = self._fd
        data = _read_fd(fd)
        if data is None and (timeout is None or timeout > 0.0) and select.select([fd], [], [], timeout)[0]:
            data = _read_fd(fd)
            if data == b"":  # readable yet empty: the far end closed
                raise CanOperationError("the serial device reports data but reads none: closed or unplugged")
        return data or b""

    def _write(self, string: str) -> None:
        """One write of the line, no tcdrain after it; wait for room only if the driver has none. (The
        stock write drains every line, and pyserial calls a write that took longer than the write
        timeout a failure even when every byte went: a loaded machine's descheduling, not the port.)"""
        fd = getattr(self, "_fd", None)  # None while the stock __init__ sets the adapter up
        if fd is None:
            super()._write(string)
            return
        timeout = self.serialPortOrig.write_timeout
        try:
            write_all(fd, string.encode() + self.LINE_TERMINATOR, timeout)
        except TimeoutError:
            raise CanOperationError(f"Could not write to serial device: no room for {timeout} s") from None
        except OSError as exc:
            raise CanOperationError(f"Could not write to serial device: {exc}") from exc

    def _take_port(self, timeout: float | None) -> bytes:
        """Through pyserial (URL handlers): one byte or the timeout, then what else is waiting."""
        port = self.serialPortOrig
        if port.timeout != timeout:
            port.timeout = timeout
        chunk = port.read(1)
        if chunk:
            waiting = port.in_waiting
            if waiting:
                chunk += port.read(waiting)
        return chunk


def _read_fd(fd: int) -> bytes | None:
    """One non-blocking read: the bytes, b"" (end of file), None (nothing there)."""
    try:
        return os.read(fd, READ_CHUNK)
    except BlockingIOError:
        return None
    except OSError as exc:
        if exc.errno == errno.EIO:  # a pty whose far end closed, a USB adapter unplugged
            raise CanOperationError("the serial device went away (EIO): closed or unplugged") from exc
        raise
