"""The bus trace of a run, one line per frame in candump -L format (as python-can's CanutilsLogWriter).

`can.LogReader` and `cantools decode` read it back. Written here rather than through CanutilsLogWriter
because that costs ~13 µs a frame (seven frames a cycle: most of a 1 kHz lockstep budget). The runner
calls commit() once a cycle: that cycle's lines go to the kernel in one write(2), so a crash, even
SIGKILL, loses no frame of a completed cycle.

BusTrace below is the reference (an f-string a frame, ~1 µs); when rig._ctext is built, BusTrace(path)
gives its C twin instead, which formats the same bytes into its own buffer (no str per line, no join) and
writes them at commit() the same way (tests/runlog/test_text_core.py holds the two to the same bytes).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import can

from rig.runlog import textcore

_FLAGS = os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_APPEND


def line_parts(msg: can.Message) -> tuple[bytes, bytes, bool]:
    """What a frame's line has besides its timestamp and data, the same for every frame of its kind
    (channel, id, direction, error): the text after "(t)", the end, and whether the data goes between."""
    channel = str(msg.channel or "can0").replace(" ", "_")
    if msg.is_error_frame:
        return f" {channel} 20000080#0000000000000000".encode("ascii"), b" R\n", False
    return f" {channel} {msg.arbitration_id:03X}#".encode("ascii"), b" R\n" if msg.is_rx else b" T\n", True


class BusTrace:
    FLUSH_EVERY = 256  # lines held at most between commits (a long configure, say)

    def __new__(cls, path: Path, core: str = "auto") -> Any:
        ctext = textcore.module(core)
        if cls is BusTrace and ctext is not None:
            return _compiled_class(ctext)(path)
        return super().__new__(cls)

    def __init__(self, path: Path, core: str = "auto") -> None:
        self._fd: int | None = os.open(path, _FLAGS, 0o644)
        self._lines: list[str] = []  # written together by commit()
        # (channel, id, is_rx, is_error_frame) -> line_parts as str (a run has about twenty)
        self._parts: dict[tuple, tuple[str, str, bool]] = {}

    def __call__(self, msg: can.Message) -> None:
        key = (msg.channel, msg.arbitration_id, msg.is_rx, msg.is_error_frame)
        parts = self._parts.get(key)
        if parts is None:
            head, tail, with_data = line_parts(msg)
            parts = self._parts[key] = (head.decode("ascii"), tail.decode("ascii"), with_data)
        data = msg.data.hex().upper() if parts[2] else ""
        lines = self._lines
        lines.append(f"({msg.timestamp:.6f}){parts[0]}{data}{parts[1]}")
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


_COMPILED: dict[int, type] = {}


def _compiled_class(ctext: Any) -> type:
    """BusTrace's C twin: calling it (the transport's tap) is rig._ctext.Trace's C call, no Python frame."""
    cls = _COMPILED.get(id(ctext))
    if cls is None:
        class CompiledBusTrace(ctext.Trace):
            FLUSH_EVERY = BusTrace.FLUSH_EVERY

            def __init__(self, path: Path) -> None:
                super().__init__(os.open(path, _FLAGS, 0o644), line_parts, self.FLUSH_EVERY)

            def close(self) -> None:
                fd = self.detach()  # commits first
                if fd >= 0:
                    os.close(fd)

            def __enter__(self) -> CompiledBusTrace:
                return self

            def __exit__(self, *exc: object) -> None:
                self.close()

        cls = _COMPILED[id(ctext)] = CompiledBusTrace
    return cls
