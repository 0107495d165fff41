"""The bus trace of a run in candump -L format (python-can's CanutilsLogWriter).

`can.LogReader` and `cantools decode` both read it back. Lines are flushed in batches: a crash can lose
at most the last batch of the trace, never a sample (those are flushed per cycle).
"""

from __future__ import annotations

from pathlib import Path

import can


class BusTrace:
    FLUSH_EVERY = 256

    def __init__(self, path: Path, channel: str = "can0") -> None:
        self._writer = can.CanutilsLogWriter(str(path), channel=channel)
        self._n = 0

    def __call__(self, msg: can.Message) -> None:
        self._writer.on_message_received(msg)
        self._n += 1
        if self._n % self.FLUSH_EVERY == 0:
            self._writer.file.flush()

    def close(self) -> None:
        self._writer.stop()

    def __enter__(self) -> BusTrace:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
