"""No signal cuts the safe stop short; the operator's e-stop (SIGUSR1, `e` + Enter) reaches the supervisor."""

import os
import signal
import threading

import pytest

from rig.safety.operator import operator_estop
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
