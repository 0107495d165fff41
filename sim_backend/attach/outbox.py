"""Output to a host that may stop reading: what the medium does not take now is kept up to a bound, and
past it whole records are dropped (counted), so the rig never waits on the host and the host never sees
half a record glued to the next. Shared by the pty and the socketcand attachments.
"""

from __future__ import annotations

from collections.abc import Callable

MAX_PENDING = 1 << 16  # bytes of output kept for a host that is not reading

# Writes what it can of the buffer without waiting; returns how many bytes it took (0: none now).
Write = Callable[[bytearray], int]


class Outbox:
    def __init__(self, record_end: bytes, limit: int = MAX_PENDING) -> None:
        self._record_end = record_end
        self._limit = limit
        self.pending = bytearray()
        self.dropped_bytes = 0  # output dropped while a host held the medium without reading

    def put(self, data: bytes, write: Write) -> None:
        """Queue `data` (whole records), write what the medium takes now, and drop past the bound."""
        self.pending += data
        self.flush(write)
        if len(self.pending) > self._limit:
            # Keep the rest of a record the medium may have taken in part, drop every record after it.
            end = self.pending.find(self._record_end)
            keep = end + len(self._record_end) if end >= 0 else len(self.pending)
            self.dropped_bytes += len(self.pending) - keep
            del self.pending[keep:]

    def flush(self, write: Write) -> None:
        while self.pending:
            n = write(self.pending)
            if not n:
                return
            del self.pending[:n]

    def clear(self) -> int:
        """Forget what is kept (the host went away); returns how many bytes that was."""
        n = len(self.pending)
        self.pending.clear()
        return n
