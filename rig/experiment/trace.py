"""The bus trace of a run, one line per frame in candump -L format (as python-can's CanutilsLogWriter).

`can.LogReader` and `cantools decode` read it back. Written here rather than through CanutilsLogWriter
because that costs ~13 µs a frame (seven frames a cycle: most of a 1 kHz lockstep budget); one
f-string is ~1 µs. The runner calls commit() once a cycle: that cycle's lines go to the kernel in one
write(2), so a crash, even SIGKILL, loses no frame of a completed cycle.
"""

from __future__ import annotations

import os
from pathlib import Path

import can


class BusTrace:
    FLUSH_EVERY = 256  # lines held at most between commits (a long configure, say)

    def __init__(self, path: Path) -> None:
        self._fd: int | None = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_APPEND, 0o644)
        self._lines: list[str] = []  # written together by commit()
        # (channel, id, is_rx) -> the line's fixed parts: " chan 181#", " R\n" (a run has about twenty)
        self._parts: dict[tuple, tuple[str, str]] = {}

    def __call__(self, msg: can.Message) -> None:
        if msg.is_error_frame:
            channel = str(msg.channel or "can0").replace(" ", "_")
            line = f"({msg.timestamp:.6f}) {channel} 20000080#0000000000000000 R\n"
        else:
            key = (msg.channel, msg.arbitration_id, msg.is_rx)
            parts = self._parts.get(key)
            if parts is None:
                channel = str(msg.channel or "can0").replace(" ", "_")
                direction = " R\n" if msg.is_rx else " T\n"
                parts = self._parts[key] = (f" {channel} {msg.arbitration_id:03X}#", direction)
            line = f"({msg.timestamp:.6f}){parts[0]}{msg.data.hex().upper()}{parts[1]}"
        lines = self._lines
        lines.append(line)
        if len(lines) >= self.FLUSH_EVERY:
            self.commit()

    def commit(self) -> None:
        """Hand every line so far to the kernel in one write."""
        if self._lines and self._fd is not None:
            view = memoryview("".join(self._lines).encode("ascii"))
            while view:
                view = view[os.write(self._fd, view):]
            self._lines.clear()

    def close(self) -> None:
        if self._fd is not None:
            self.commit()
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> BusTrace:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
