"""The operator's e-stop while `rig run` runs: SIGUSR1 from anywhere, or `e` + Enter on the terminal.

Both only set a flag on the supervisor (`request_estop`), so the loop trips at its next check and stops
through the same safe path as any other trip. The terminal reader is a thread that polls stdin with a
timeout (select), so it never blocks the end of the run; it only starts when stdin is a tty, or when a
file descriptor is handed to it (the tests use a pipe). If it dies mid-run (a read error, or stdin
closed) it says so in one line on stderr.
"""

from __future__ import annotations

import contextlib
import os
import select
import sys
import threading
from collections.abc import Callable

from .signals import run_signals

Request = Callable[[str], None]
ESTOP_KEY = "e"


class StdinEstop:
    """Reads lines from a file descriptor; a line that is just `e` (any case) requests the e-stop."""

    def __init__(self, request: Request, fd: int, *, poll_s: float = 0.1) -> None:
        self._request = request
        self._fd = fd
        self._poll_s = poll_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="estop-stdin", daemon=True)
        self.error: BaseException | None = None

    def start(self) -> None:
        self._thread.start()

    def _run(self) -> None:
        pending = b""
        try:
            while not self._stop.is_set():
                ready, _, _ = select.select([self._fd], [], [], self._poll_s)
                if not ready:
                    continue
                chunk = os.read(self._fd, 256)
                if not chunk:  # end of file: nobody can type any more
                    self._warn("stdin closed")
                    return
                pending += chunk
                *lines, pending = pending.split(b"\n")
                for line in lines:
                    if line.strip().lower() == ESTOP_KEY.encode():
                        self._request(f"'{ESTOP_KEY}' + Enter on stdin")
        except (OSError, ValueError) as exc:  # stdin closed under us: the e-stop by signal still works
            self.error = exc
            self._warn(f"{type(exc).__name__}: {exc}")

    def _warn(self, why: str) -> None:
        """One line when the key stops working mid-run, so the operator does not rely on a dead e-stop."""
        if not self._stop.is_set():
            print(f"rig: warning: the '{ESTOP_KEY}' + Enter e-stop no longer works ({why}); "
                  "stop with SIGUSR1 or Ctrl-C instead", file=sys.stderr, flush=True)

    def stop(self, timeout: float = 1.0) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout)


@contextlib.contextmanager
def operator_estop(request: Request, *, stdin_fd: int | None = None, stdin: bool = True):
    """SIGUSR1 (main thread only) and the terminal reader, both calling `request`, for the block's length.

    stdin_fd None: the process's stdin if it is a tty, else no reader; stdin False: no reader (a screen
    that reads the terminal itself, rig jog's, has its own e key). SIGUSR1 goes through the run's signal
    policy (rig.safety.signals), which every other signal shares.
    """
    if stdin_fd is None and stdin:
        with contextlib.suppress(AttributeError, ValueError, OSError):
            if sys.stdin is not None and sys.stdin.isatty():
                stdin_fd = sys.stdin.fileno()
    reader = StdinEstop(request, stdin_fd) if stdin_fd is not None else None
    with run_signals() as policy, policy.estop(request):
        if reader is not None:
            reader.start()
        try:
            yield reader
        finally:
            if reader is not None:
                reader.stop()
