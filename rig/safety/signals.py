"""Every catchable signal ends a run in the safe state, however many come and whenever they come.

One handler owns all of CAUGHT from before the first frame is sent until the safe state is on the wire
and stop.json is on disk (`RunSignals`, a context around the whole run). Until the run starts to stop,
the first signal stops it: SIGINT raises KeyboardInterrupt, SIGUSR1 is the operator's e-stop (the
supervisor trips at its next check) and every other one raises `Terminated` naming it, so the run
unwinds through `Rig.__exit__`. From the first raise, from `hold()`, and inside `RunStack.__exit__`
(the stack that holds the rig, unwinding), every signal is only counted in `received`: a second Ctrl-C,
a storm of SIGUSR1 or a SIGHUP during the safe state or `finish()` cannot cut the stop short, and none is
put back to its default (for most of them: kill the process) before the context ends.

SIGPIPE is also what the kernel sends a thread that writes to a closed pipe or socket (a reader that went
away, a Foxglove viewer that closed its tab): that must not stop a run. It stays blocked in the main
thread (and so in every thread made during the run), where such writes just fail with EPIPE as they do
under Python's default. A SIGPIPE sent to the process (`kill -PIPE`) reaches the handler through a
thread made before the run that does not block it (numpy's BLAS workers; they never write to a pipe,
and the Foxglove server's Rust sockets send with MSG_NOSIGNAL), or else stays pending until a watcher
thread takes it (sigwaitinfo) and, unless this process sent it, hands it to the main thread.
"""

from __future__ import annotations

import _thread
import collections
import contextlib
import os
import signal
import threading
from collections.abc import Callable, Iterator
from types import FrameType

from rig.errors import Terminated

CAUGHT: tuple[signal.Signals, ...] = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP", "SIGQUIT", "SIGUSR1", "SIGUSR2",
                                       "SIGPIPE", "SIGALRM", "SIGXCPU", "SIGXFSZ") if hasattr(signal, name))
ESTOP_SIGNAL = getattr(signal, "SIGUSR1", None)
_PIPE = getattr(signal, "SIGPIPE", None)
_WATCH = _PIPE is not None and hasattr(signal, "sigwaitinfo") and hasattr(signal, "pthread_sigmask")
WATCH_JOIN_S = 1.0  # bound on the watcher's end once woken (it ends at once)

Request = Callable[[str], None]

_active: RunSignals | None = None  # the one in force (contexts nest: the outermost owns the handlers)


def _stop_for(sig: signal.Signals) -> BaseException:
    if sig == signal.SIGINT:
        return KeyboardInterrupt()
    if sig == ESTOP_SIGNAL:  # no supervisor yet (start-up): the run stops before anything moves
        return Terminated(f"emergency stop by the operator ({sig.name})", check="operator_estop")
    return Terminated(f"terminated by {sig.name}", check=sig.name.lower())


class RunSignals:
    """The handler of every signal in CAUGHT for the block's length (main thread only; elsewhere a no-op,
    as signal handlers belong to the main thread)."""

    def __init__(self) -> None:
        self.received: collections.Counter[str] = collections.Counter()  # every signal that came, by name
        self.stopping = False  # from the first stop on, signals are counted only
        self.installed = False
        self._estop: Request | None = None
        self._previous: dict[signal.Signals, object] = {}
        self._mask: set[signal.Signals] | None = None
        self._watcher: threading.Thread | None = None
        self._done = threading.Event()

    # ---- the policy ------------------------------------------------------------------------------------

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        sig = signal.Signals(signum)
        self.received[sig.name] += 1
        if not self.stopping and _unwinding(frame):
            self.stopping = True  # a run stack is on its way to the safe state already: never cut it short
        if self.stopping:
            return
        if sig == ESTOP_SIGNAL and self._estop is not None:
            self._estop(sig.name)  # the supervisor trips at its next check, through the same safe path
            return
        self.stopping = True  # before the raise: nothing raises again while the run unwinds
        raise _stop_for(sig)

    def hold(self) -> None:
        """From now on every signal is counted only: the run is stopping (or has stopped)."""
        self.stopping = True

    @contextlib.contextmanager
    def estop(self, request: Request) -> Iterator[None]:
        """While the block runs, SIGUSR1 calls `request(name)` (the supervisor's e-stop), never raises."""
        self._estop = request
        try:
            yield
        finally:
            self._estop = None

    def late(self) -> str:
        """Every signal counted, for one line ('' when none): 'SIGUSR1 x200, SIGHUP'."""
        return ", ".join(f"{name} x{n}" if n > 1 else name for name, n in self.received.items())

    # ---- install and restore ---------------------------------------------------------------------------

    def __enter__(self) -> RunSignals:
        if threading.current_thread() is not threading.main_thread():
            return self
        for sig in CAUGHT:
            self._previous[sig] = signal.signal(sig, self._on_signal)
        self.installed = True
        if _WATCH:
            self._mask = signal.pthread_sigmask(signal.SIG_BLOCK, {_PIPE})
            self._watcher = threading.Thread(target=self._watch, name="sigpipe-watch", daemon=True)
            self._watcher.start()
        return self

    def _watch(self) -> None:
        # sigwaitinfo, not sigtimedwait: CPython 3.11's sigtimedwait returns a made-up siginfo when a stop
        # (SIGSTOP, then SIGCONT) outlasts its timeout. __exit__ wakes this wait with a SIGPIPE of its own.
        while True:
            info = signal.sigwaitinfo({_PIPE})
            if self._done.is_set():
                return
            if info.si_pid != os.getpid():  # sent from outside; this process's own is no request
                _thread.interrupt_main(_PIPE)  # runs _on_signal in the main thread, as a delivery would

    def __exit__(self, *exc: object) -> None:
        if not self.installed:
            return
        watcher, self._watcher = self._watcher, None
        if watcher is not None:
            self._done.set()
            with contextlib.suppress(ProcessLookupError):
                signal.pthread_kill(watcher.ident, _PIPE)  # wake it: a thread-directed SIGPIPE of its own
            watcher.join(WATCH_JOIN_S)
        # handlers first, the mask last: a SIGPIPE left pending in the main thread (a write that failed
        # with EPIPE) then meets Python's SIG_IGN again and is discarded
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous = {}
        if self._mask is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, self._mask)
            self._mask = None
        self.installed = False


class RunStack(contextlib.ExitStack):
    """The ExitStack that holds the rig: its unwinding holds the run's signals before any step of it runs.

    hold() cannot be the stack's first callback: a signal handled inside ExitStack.__exit__ between two
    callbacks would raise out of it and skip the rest (the safe state among them). So the handler looks
    at what it interrupted: anything under RunStack.__exit__ is counted, never raised into.
    """

    def __exit__(self, *exc: object) -> bool:
        active().hold()
        return super().__exit__(*exc)


_EXIT_CODE = RunStack.__exit__.__code__


def _unwinding(frame: FrameType | None) -> bool:
    """Whether the interrupted code runs under a RunStack's __exit__ (the run unwinding to the safe state)."""
    while frame is not None:
        if frame.f_code is _EXIT_CODE:
            return True
        frame = frame.f_back
    return False


@contextlib.contextmanager
def run_signals() -> Iterator[RunSignals]:
    """The run's signal policy: the one in force if a caller (the CLI) installed it, else a new one."""
    global _active
    if _active is not None:
        yield _active
        return
    policy = RunSignals()
    with policy:
        _active = policy if policy.installed else None
        try:
            yield policy
        finally:
            _active = None


def active() -> RunSignals:
    """The policy in force, or an inactive one (a thread other than the main one: nothing to hold)."""
    return _active if _active is not None else RunSignals()
