"""Writing a non-blocking descriptor (a serial device node or a pty) whole: the serial transport's and
uarm-slcan's one way to send bytes past pyserial."""

from __future__ import annotations

import os
import select
import time


def write_all(fd: int, data: bytes, timeout: float | None) -> None:
    """All of `data` on `fd`, in one write when the driver has room (always, at a cycle's few bytes); else
    wait for room, at most `timeout` s since the driver first had none (None: as long as it takes).
    TimeoutError when no room came; any other OSError as it comes."""
    view = memoryview(data)
    end: float | None = None
    while view:
        try:
            view = view[os.write(fd, view):]
            continue
        except BlockingIOError:
            pass
        now = time.monotonic()
        if end is None and timeout is not None:
            end = now + timeout
        left = None if end is None else end - now
        if (left is not None and left <= 0.0) or not select.select([], [fd], [], left)[1]:
            raise TimeoutError(f"no room to write for {timeout} s")
