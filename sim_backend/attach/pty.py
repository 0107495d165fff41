"""A pseudo-terminal whose far end looks like a serial adapter's device node.

The simulator keeps the master; a host opens the slave's path (`/dev/pts/N`) with pyserial, exactly as it
would a USB adapter. The simulator does not keep the slave open itself, so the master reports a hang-up
while no host has it open: output is then discarded (a bus nobody listens to), instead of piling up for
a host that connects later. Writes never block: a host that holds the port but stops reading must not
stall the simulated rig, so unread output is kept up to a bound and then dropped (counted), always at a
record boundary so the host never sees half a frame glued to the next.
"""

from __future__ import annotations

import errno
import os
import select
import time
import tty

from .outbox import MAX_PENDING, Outbox

__all__ = ["MAX_PENDING", "PtyEndpoint"]


class PtyEndpoint:
    def __init__(self, *, record_end: bytes) -> None:
        self._master, slave = os.openpty()
        try:
            tty.setraw(slave)  # no echo, no CR/LF translation (pyserial sets raw again on open)
            self.path = os.ttyname(slave)
        finally:
            os.close(slave)
        os.set_blocking(self._master, False)
        self._poll = select.poll()
        self._poll.register(self._master, select.POLLIN)
        self._out = Outbox(record_end)
        self.unheard_bytes = 0  # output discarded while no host had the port open
        self.hangups = 0  # times a read found no host on the slave side (a host closed the port)
        self._closed = False
        self._present = False  # a host had the slave open at the last poll (no hang-up reported)

    @property
    def dropped_bytes(self) -> int:
        """Output dropped while a host held the port without reading."""
        return self._out.dropped_bytes

    @property
    def connected(self) -> bool:
        """A host has the slave side open (asked of the pty now)."""
        self._present = not any(ev & select.POLLHUP for _, ev in self._poll.poll(0))
        return self._present

    @property
    def present(self) -> bool:
        """A host had the slave side open at the last read or write: what that poll said, no new syscall."""
        return self._present

    def read(self, timeout: float) -> bytes:
        """Bytes from the host, waiting at most `timeout` s; b"" when none came (or no host is there).

        The poll that waits also says whether a host is there (a hung-up master reports POLLHUP at
        once), so `present` is known after every read without another syscall."""
        events = self._poll.poll(timeout * 1000.0)
        if not events:
            self._present = True
            return b""
        revents = events[0][1]
        self._present = not revents & select.POLLHUP
        if revents & select.POLLIN:
            try:
                return os.read(self._master, 4096)
            except BlockingIOError:
                return b""
            except OSError as exc:
                if exc.errno != errno.EIO:  # EIO: the host closed its side just now
                    raise
        # Hung up: no host. poll() returns at once in that state, so wait here instead of spinning.
        self.hangups += 1
        self._discard()
        time.sleep(timeout)
        return b""

    def write(self, data: bytes) -> None:
        """Queue `data` (whole records) and write what the pty takes now.

        A host seen at the last poll is taken to be there still (one that left since makes the write fail
        with EIO, handled below, or the bytes wait in a port nobody has open, which the next host's open
        flushes); with none seen, the pty is asked again, so a host that has just opened it gets them."""
        if not (self._present or self.connected):
            self.unheard_bytes += len(data)
            self._discard()
            return
        try:
            self._out.put(data, self._write)
        except OSError as exc:
            if exc.errno != errno.EIO:
                raise
            self._discard()

    def flush(self) -> None:
        try:
            self._out.flush(self._write)
        except OSError as exc:
            if exc.errno != errno.EIO:  # EIO: the host closed its side just now
                raise
            self._discard()

    def _write(self, data: bytearray) -> int:
        try:
            return os.write(self._master, data)
        except BlockingIOError:
            return 0

    def _discard(self) -> None:
        self.unheard_bytes += self._out.clear()

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            os.close(self._master)
