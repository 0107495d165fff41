"""Signals around the loop: SIGTERM unwinds like Ctrl-C, and no signal can cut the safe stop short.

A second Ctrl-C while the drives are being told to stop would raise KeyboardInterrupt in the middle of
`Rig.deactivate` and skip the brake or the disable frame. `SignalGuard.hold()` is armed as the first thing
that runs when the loop unwinds (push it last on the ExitStack) and `release()` as the last (push it first):
in between, SIGINT and SIGTERM are recorded in `deferred` and otherwise ignored.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable
from types import FrameType
from typing import Any

GUARDED = (signal.SIGINT, signal.SIGTERM)

Handler = Callable[[int, FrameType | None], Any] | int | None


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


class SignalGuard:
    def __init__(self, signals: tuple[signal.Signals, ...] = GUARDED) -> None:
        self._signals = signals
        self._previous: dict[signal.Signals, Handler] = {}
        self.deferred: list[str] = []  # names of the signals that arrived while held

    @property
    def holding(self) -> bool:
        return bool(self._previous)

    def _record(self, signum: int, frame: FrameType | None) -> None:
        self.deferred.append(signal.Signals(signum).name)

    def hold(self) -> None:
        """From now until release(), the guarded signals are recorded instead of acted on."""
        if self._previous or not _main_thread():  # signal handlers belong to the main thread
            return
        for sig in self._signals:
            self._previous[sig] = signal.signal(sig, self._record)

    def release(self) -> None:
        """Put back the handlers hold() replaced; safe to call without hold()."""
        previous, self._previous = self._previous, {}
        for sig, handler in previous.items():
            signal.signal(sig, handler)
