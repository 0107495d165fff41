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

MAX_PENDING = 1 << 16  # bytes of output kept for a host that is not reading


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
        self._record_end = record_end
        self._pending = bytearray()
        self.dropped_bytes = 0  # output dropped while a host held the port without reading
        self.unheard_bytes = 0  # output discarded while no host had the port open
        self._closed = False

    @property
    def connected(self) -> bool:
        """A host has the slave side open."""
        return not any(ev & select.POLLHUP for _, ev in self._poll.poll(0))

    def read(self, timeout: float) -> bytes:
        """Bytes from the host, waiting at most `timeout` s; b"" when none came (or no host is there)."""
        events = self._poll.poll(timeout * 1000.0)
        if not events:
            return b""
        revents = events[0][1]
        if revents & select.POLLIN:
            try:
                return os.read(self._master, 4096)
            except BlockingIOError:
                return b""
            except OSError as exc:
                if exc.errno != errno.EIO:  # EIO: the host closed its side just now
                    raise
        # Hung up: no host. poll() returns at once in that state, so wait here instead of spinning.
        self._discard()
        time.sleep(timeout)
        return b""

    def write(self, data: bytes) -> None:
        """Queue `data` (whole records) and write what the pty takes now."""
        if not self.connected:
            self.unheard_bytes += len(data)
            self._discard()
            return
        self._pending += data
        self.flush()
        if len(self._pending) > MAX_PENDING:
            self._drop_whole_records()

    def flush(self) -> None:
        while self._pending:
            try:
                n = os.write(self._master, self._pending)
            except BlockingIOError:
                return
            except OSError as exc:
                if exc.errno != errno.EIO:
                    raise
                self._discard()
                return
            del self._pending[:n]

    def _discard(self) -> None:
        self.unheard_bytes += len(self._pending)
        self._pending.clear()

    def _drop_whole_records(self) -> None:
        # Keep the rest of a record the pty may have taken in part, drop every record after it.
        end = self._pending.find(self._record_end)
        keep = end + len(self._record_end) if end >= 0 else len(self._pending)
        self.dropped_bytes += len(self._pending) - keep
        del self._pending[keep:]

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            os.close(self._master)
