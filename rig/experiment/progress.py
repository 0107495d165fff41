"""Progress on stderr with Rich, only when stderr is a terminal: a pipe or a file gets nothing from here.

The loop calls the bar every cycle, so an update is a clock read and a compare; Rich redraws at most
REDRAW_S apart, from the caller's thread (no refresh thread taking the GIL from a wall-clock loop).
Rich comes with the `monitor` extra; without it the bar is silent rather than hand-drawn.
"""

from __future__ import annotations

import contextlib
import sys
import time
from collections.abc import Iterator
from typing import Any, TextIO

REDRAW_S = 0.1


def _columns() -> tuple[Any, ...]:
    import rich.progress as rp

    return (rp.TextColumn("{task.description:<8}"), rp.BarColumn(), rp.MofNCompleteColumn(),
            rp.TimeElapsedColumn(), rp.TimeRemainingColumn())


@contextlib.contextmanager
def rich_progress(stream: TextIO | None = None) -> Iterator[Any | None]:
    """A started rich.progress.Progress on stream (stderr), or None when it is not a terminal or Rich is
    missing; for a caller with several tasks (a campaign's sweep or tune)."""
    stream = stream or sys.stderr
    if not stream.isatty():
        yield None
        return
    try:
        from rich.console import Console
        from rich.progress import Progress
    except ImportError:
        yield None
        return
    with Progress(*_columns(), console=Console(file=stream), auto_refresh=False) as progress:
        yield progress


class ProgressBar:
    """One task's bar: call it with (done, total) as often as you like; finish() ends a bar stopped short."""

    def __init__(self, label: str, stream: TextIO | None = None) -> None:
        self.label = label
        self.stream = stream or sys.stderr
        self._last = 0.0
        self._stack: contextlib.ExitStack | None = None
        self._progress: Any | None = None
        self._task: Any = None
        self._enabled = self.stream.isatty()

    def __call__(self, done: int, total: int) -> None:
        if not self._enabled:
            return
        now = time.monotonic()
        if done < total and now - self._last < REDRAW_S:
            return
        self._last = now
        if self._progress is None:
            self._stack = contextlib.ExitStack()
            self._progress = self._stack.enter_context(rich_progress(self.stream))
            if self._progress is None:  # no Rich: stay silent from now on
                self._enabled = False
                return
            self._task = self._progress.add_task(self.label, total=total)
        try:
            self._progress.update(self._task, completed=done, total=total)
            self._progress.refresh()
        except OSError:  # the terminal went away (a closed stderr): the run goes on without its bar
            self._progress = None
            self._enabled = False
            return
        if done >= total:
            self.finish()

    def finish(self) -> None:
        if self._stack is not None:
            self._stack.close()
            self._stack = None
        self._progress = None
        self._enabled = False
