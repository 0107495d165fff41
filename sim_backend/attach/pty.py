"""A pseudo-terminal whose far end looks like a serial adapter's device node.

The simulator keeps the master; a host opens the slave's path (`/dev/pts/N`) with pyserial, exactly as it
would a USB adapter. Writes never block: a host that stops reading must not stall the simulated rig, so
unread output is kept up to a bound and then dropped (counted), always at a record boundary so the host
never sees half a frame glued to the next.
"""

from __future__ import annotations

import errno
import os
import select
import tty

MAX_PENDING = 1 << 16  # bytes of output kept for a host that is not reading


class PtyEndpoint:
    def __init__(self, *, record_end: bytes) -> None:
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)  # no echo, no CR/LF translation, before any host opens it
        os.set_blocking(self._master, False)
        self.path = os.ttyname(self._slave)
        self._record_end = record_end
        self._pending = bytearray()
        self.dropped_bytes = 0
        self._closed = False

    def read(self, timeout: float) -> bytes:
        """Bytes from the host, waiting at most `timeout` s; b"" when none came."""
        ready, _, _ = select.select([self._master], [], [], timeout)
        if not ready:
            return b""
        try:
            return os.read(self._master, 4096)
        except BlockingIOError:
            return b""
        except OSError as exc:
            if exc.errno == errno.EIO:  # no slave side open at this instant: nothing to read
                return b""
            raise

    def write(self, data: bytes) -> None:
        """Queue `data` (whole records) and write what the pty takes now."""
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
            del self._pending[:n]

    def _drop_whole_records(self) -> None:
        # Keep the rest of a record the pty may have taken in part, drop every record after it.
        end = self._pending.find(self._record_end)
        keep = end + len(self._record_end) if end >= 0 else len(self._pending)
        self.dropped_bytes += len(self._pending) - keep
        del self._pending[keep:]

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass
