"""One thread that runs an attachment's poll step until stopped, and never hides its failure.

Every poll waits at most `poll_timeout` s, so a stop request is seen within that time. The first
exception ends the thread; it is kept and raised again by `stop()` (and by `check()` meanwhile), so a
simulated node that died is a reported error, not a silent bus.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

from sim_backend.errors import SimError


class PollThread:
    def __init__(self, name: str, poll: Callable[[float], None], *, poll_timeout: float = 0.02) -> None:
        self.name = name
        self._poll = poll
        self._poll_timeout = poll_timeout
        self._stop = threading.Event()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)

    def start(self) -> None:
        self._thread.start()

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                self._poll(self._poll_timeout)
        except BaseException as exc:  # kept, and raised again by stop()/check()
            self._error = exc

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def check(self) -> None:
        """Raise the thread's failure now, if it has failed."""
        if self._error is not None:
            err = self._error
            raise SimError(f"{self.name} failed: {type(err).__name__}: {err}") from err

    def stop(self, timeout: float = 2.0) -> None:
        """Ask the thread to end, wait at most `timeout` s, then report how it ended."""
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout)
        if self._thread.is_alive():
            raise SimError(f"{self.name} did not stop within {timeout} s")
        self.check()
