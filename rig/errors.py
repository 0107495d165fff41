"""Errors a user can expect: the CLI prints them as one line, never as a traceback."""


class RigError(Exception):
    """Base of every expected failure of the host side (bad config, silent node, tripped check...)."""


class BusLost(RigError):
    """The bus stopped carrying frames mid-run (sending or receiving failed, the line closed at the far
    end): the run's stop names check bus_lost. The safe state cannot reach the drives then; their own
    watchdogs brake and disable them watchdog_s after the last command."""

    check = "bus_lost"


class Terminated(BaseException):
    """SIGTERM, turned into an exception so a run unwinds through the safe state. A BaseException, as
    KeyboardInterrupt is: code that keeps an Exception as a failure (the simulated bus, a transport
    wrapping what its driver raised) must not turn the operator's stop into a bus error. `check` names
    the stop in stop.json: the signal's name in lower case (sigterm, sighup, ...)."""

    def __init__(self, message: str, check: str = "sigterm") -> None:
        super().__init__(message)
        self.check = check
