"""The bus trace of a run, one line per frame in candump -L format (as python-can's CanutilsLogWriter).

`can.LogReader` and `cantools decode` read it back. Written here rather than through CanutilsLogWriter
because that costs ~13 µs a frame (seven frames a cycle: most of a 1 kHz lockstep budget); one
f-string is ~1 µs. Lines are flushed in batches: a crash can lose at most the last batch of the trace,
never a sample (those are flushed per cycle).
"""

from __future__ import annotations

from pathlib import Path

import can


class BusTrace:
    FLUSH_EVERY = 256

    def __init__(self, path: Path) -> None:
        self._file = open(path, "w", encoding="ascii")  # noqa: SIM115 - closed in close()
        self._lines: list[str] = []  # written and flushed together, FLUSH_EVERY at a time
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
            self._write()

    def _write(self) -> None:
        self._file.write("".join(self._lines))
        self._file.flush()
        self._lines.clear()

    def close(self) -> None:
        if not self._file.closed:
            self._write()
            self._file.close()

    def __enter__(self) -> BusTrace:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
