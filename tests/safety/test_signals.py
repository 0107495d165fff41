"""No signal cuts the safe stop short; the operator's e-stop (SIGUSR1, `e` + Enter) reaches the supervisor."""

import os
import signal
import threading
import time

import pytest

from rig.safety.operator import StdinEstop, operator_estop
from rig.safety.signals import SignalGuard

WAIT_S = 5.0  # bound on waiting for the reader thread; it answers within its 0.1 s poll


def test_a_second_ctrl_c_during_the_safe_stop_is_deferred_not_raised():
    sent = []
    guard = SignalGuard()
    guard.hold()
    try:
        for step in ("zero torque", "brakes on", "drives disabled"):
            os.kill(os.getpid(), signal.SIGINT)  # an impatient operator, once per step
            sent.append(step)
    finally:
        guard.release()
    assert sent == ["zero torque", "brakes on", "drives disabled"]
    assert guard.deferred == ["SIGINT"] * 3
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_sigterm_is_held_too_and_handlers_come_back():
    def raiser(signum, frame):
        raise RuntimeError("would have cut the stop short")

    previous = signal.signal(signal.SIGTERM, raiser)
    try:
        guard = SignalGuard()
        guard.hold()
        os.kill(os.getpid(), signal.SIGTERM)
        guard.release()
        assert guard.deferred == ["SIGTERM"]
        assert signal.getsignal(signal.SIGTERM) is raiser
        with pytest.raises(RuntimeError):
            os.kill(os.getpid(), signal.SIGTERM)
    finally:
        signal.signal(signal.SIGTERM, previous)


def test_release_without_hold_is_harmless():
    SignalGuard().release()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_sigusr1_requests_the_estop_and_the_handler_is_restored():
    requests = []
    before = signal.getsignal(signal.SIGUSR1)
    with operator_estop(requests.append, stdin_fd=None):
        os.kill(os.getpid(), signal.SIGUSR1)
    assert requests == ["SIGUSR1"]
    assert signal.getsignal(signal.SIGUSR1) == before


def test_e_and_enter_on_the_terminal_requests_the_estop():
    seen = threading.Event()
    requests = []

    def request(source):
        requests.append(source)
        seen.set()

    r, w = os.pipe()
    try:
        with operator_estop(request, stdin_fd=r) as reader:
            os.write(w, b"hello\nnot e\n")
            os.write(w, b"  E \n")
            assert seen.wait(WAIT_S)
        assert reader.error is None
    finally:
        os.close(r)
        os.close(w)
    assert requests == ["'e' + Enter on stdin"]


def _stopped_by_itself(reader: StdinEstop) -> None:
    """Wait (bounded) for the reader thread to end on its own, before stop() is asked for."""
    end = time.monotonic() + WAIT_S
    while reader._thread.is_alive() and time.monotonic() < end:
        time.sleep(0.01)
    assert not reader._thread.is_alive()


def test_a_reader_that_dies_on_a_read_error_says_so_once_on_stderr(tmp_path, capfd):
    fd = os.open(tmp_path, os.O_RDONLY)  # select says a directory is readable; read() raises EISDIR
    try:
        reader = StdinEstop(lambda source: None, fd)
        reader.start()
        _stopped_by_itself(reader)
        reader.stop()
    finally:
        os.close(fd)
    assert isinstance(reader.error, OSError)
    lines = capfd.readouterr().err.splitlines()
    assert len(lines) == 1 and "'e' + Enter e-stop no longer works" in lines[0]
    assert "IsADirectoryError" in lines[0]


def test_a_reader_whose_stdin_closes_says_so_on_stderr(capfd):
    r, w = os.pipe()
    try:
        reader = StdinEstop(lambda source: None, r)
        reader.start()
        os.close(w)
        _stopped_by_itself(reader)
        reader.stop()
    finally:
        os.close(r)
    lines = capfd.readouterr().err.splitlines()
    assert len(lines) == 1 and "stdin closed" in lines[0]


def test_a_reader_stopped_at_the_end_of_the_run_says_nothing(capfd):
    r, w = os.pipe()
    try:
        with operator_estop(lambda source: None, stdin_fd=r):
            pass
    finally:
        os.close(r)
        os.close(w)
    assert capfd.readouterr().err == ""
