"""The bus trace of a run, one line per frame in candump -L format (as python-can's CanutilsLogWriter).

`can.LogReader` and `cantools decode` read it back. Written here rather than through CanutilsLogWriter
because that costs most of a 1 kHz lockstep cycle at seven frames a cycle (docs/performance.md). The runner
calls commit() once a cycle: that cycle's lines go to the kernel in one write(2), so a crash, even
SIGKILL, loses no frame of a completed cycle.

BusTrace below is the reference (an f-string a frame); when rig._ctext is built, BusTrace(path)
gives its C twin instead, which formats the same bytes into its own buffer (no str per line, no join) and
writes them at commit() the same way (tests/runlog/test_text_core.py holds the two to the same bytes).

A full disk is one DiskFull from commit(), never a line cut in two: the write is finished into the trace's
stop room (reserved beside it at the start), where the safe stop's lines go too; without one, the file
goes back to its last whole line and the trace writes nothing more. The file is opened without
truncating, so the room that rig.runlog.space reserved beyond its end serves the appends; close() gives
back the part not used.
"""

from __future__ import annotations

import errno
import os
import stat
from collections.abc import Callable
from pathlib import Path
from typing import Any

import can

from rig.runlog import textcore
from rig.runlog.space import DiskFull, reserve_path

_FLAGS = os.O_WRONLY | os.O_CREAT | os.O_APPEND
_FULL = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)


def _open(path: Path) -> int:
    fd = os.open(path, _FLAGS, 0o644)
    if os.fstat(fd).st_size:  # an old trace in a reused folder (a fresh one is empty, its room reserved)
        os.ftruncate(fd, 0)
    return fd


def _cut_to_last_line(fd: int) -> int:
    """Truncate fd after its last newline (a write that ran out of room stops mid-line); its new size."""
    size = os.fstat(fd).st_size
    at = size
    while at > 0:
        start = max(0, at - 4096)
        chunk = os.pread(fd, at - start, start)
        nl = chunk.rfind(b"\n")
        if nl >= 0:
            at = start + nl + 1
            break
        at = start
    os.ftruncate(fd, at)
    return at


def _on_full(fd: int, path: Path, exc: OSError, retry: Callable[[], None]) -> DiskFull:
    """A commit that ran out of room: the trace's stop room (rig.runlog.space's `.reserve-bus.log`) is
    given back and the write finished into it, so the lines stay whole and the safe stop that follows
    is traced too. Without a stop room, or when it is not enough, the file is cut back to its last whole
    line and fd points at /dev/null from then on (the compiled trace keeps the unwritten part of its
    buffer, which starts mid-line). Either way the run must stop: the DiskFull to raise."""
    room = reserve_path(path)
    try:
        room.unlink()
        retry()
        return DiskFull(f"{path}: the disk is full ({exc.strerror}); the trace's stop room takes the "
                        "safe stop")
    except FileNotFoundError:
        pass
    except OSError as again:
        if again.errno not in _FULL:
            raise
    size = _cut_to_last_line(fd)
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, fd)
    os.close(null)
    return DiskFull(f"{path}: the disk is full after {size} bytes of whole lines ({exc.strerror}); the "
                    "trace stops there")


def _give_back(fd: int) -> None:
    """The reserved room beyond the file's end goes back (a regular file; /dev/null has none)."""
    st = os.fstat(fd)
    if stat.S_ISREG(st.st_mode):
        os.ftruncate(fd, st.st_size)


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
        self.path = path
        self._fd: int | None = _open(path)
        self._lines: list[str] = []  # written together by commit()
        self._unwritten = memoryview(b"")  # what a commit that ran out of room did not write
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
            self._unwritten = memoryview("".join(self._lines).encode("ascii"))
            self._lines.clear()
            try:
                self._write()
            except OSError as exc:
                if exc.errno not in _FULL:
                    raise
                raise _on_full(self._fd, self.path, exc, self._write) from None

    def _write(self) -> None:
        view = self._unwritten
        while view:
            view = self._unwritten = view[os.write(self._fd, view):]

    def close(self) -> None:
        if self._fd is not None:
            try:
                self.commit()
            finally:
                _give_back(self._fd)
                os.close(self._fd)
                self._fd = None

    def __enter__(self) -> BusTrace:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class NoTrace:
    """BusTrace's stand-in when the run writes no bus.log (run.outputs without trace): takes every frame,
    keeps none."""

    def __call__(self, msg: can.Message) -> None:
        pass

    def commit(self) -> None:
        pass

    def close(self) -> None:
        pass

    def __enter__(self) -> NoTrace:
        return self

    def __exit__(self, *exc: object) -> None:
        pass


_COMPILED: dict[int, type] = {}


def _compiled_class(ctext: Any) -> type:
    """BusTrace's C twin: calling it (the transport's tap) is rig._ctext.Trace's C call, no Python frame."""
    cls = _COMPILED.get(id(ctext))
    if cls is None:
        class CompiledBusTrace(ctext.Trace):
            FLUSH_EVERY = BusTrace.FLUSH_EVERY

            def __init__(self, path: Path) -> None:
                self.path = path
                self._fileno = _open(path)
                super().__init__(self._fileno, line_parts, self.FLUSH_EVERY)

            _commit = ctext.Trace.commit

            def commit(self) -> None:  # the runner's, once a cycle
                try:
                    self._commit()
                except OSError as exc:
                    if exc.errno not in _FULL:
                        raise
                    raise _on_full(self._fileno, self.path, exc, self._commit_c) from None

            def _commit_c(self) -> None:
                self._commit()

            def close(self) -> None:
                try:
                    self.commit()
                finally:
                    fd = self.detach()  # nothing left to commit, or only what now goes to /dev/null
                    if fd >= 0:
                        _give_back(fd)
                        os.close(fd)

            def __enter__(self) -> CompiledBusTrace:
                return self

            def __exit__(self, *exc: object) -> None:
                self.close()

        cls = _COMPILED[id(ctext)] = CompiledBusTrace
    return cls
