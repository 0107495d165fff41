"""Every catchable signal stops once and none cuts the safe stop short; the operator's e-stop (SIGUSR1,
`e` + Enter) reaches the supervisor."""

import os
import signal
import subprocess
import threading
import time

import pytest

from rig.errors import Terminated
from rig.safety.operator import StdinEstop, operator_estop
from rig.safety.signals import CAUGHT, RunSignals, RunStack

WAIT_S = 5.0  # bound on waiting for the reader thread; it answers within its 0.1 s poll


def test_the_first_signal_stops_and_every_later_one_is_counted_only():
    sent = []
    with RunSignals() as policy:
        with pytest.raises(Terminated) as raised:
            os.kill(os.getpid(), signal.SIGHUP)
        for step in ("zero torque", "brakes on", "drives disabled"):
            os.kill(os.getpid(), signal.SIGINT)  # an impatient operator, once per step
            os.kill(os.getpid(), signal.SIGHUP)
            sent.append(step)
    assert raised.value.check == "sighup" and "SIGHUP" in str(raised.value)
    assert sent == ["zero torque", "brakes on", "drives disabled"]
    assert policy.received == {"SIGHUP": 4, "SIGINT": 3}


def _kill_from_outside(sig: signal.Signals) -> None:
    """sig from another process, as an operator's kill(1) sends it (a SIGPIPE this process sends itself
    is no request: the policy's watcher leaves it)."""
    subprocess.run(["kill", "-s", sig.name.removeprefix("SIG"), str(os.getpid())], check=True, timeout=WAIT_S)


@pytest.mark.parametrize("sig", CAUGHT, ids=lambda s: s.name)
def test_every_caught_signal_raises_once_and_its_handler_comes_back(sig):
    before = signal.getsignal(sig)
    with RunSignals() as policy:
        with pytest.raises((Terminated, KeyboardInterrupt)):
            _kill_from_outside(sig)
            _wait_for(lambda: False, WAIT_S)  # SIGPIPE may come through the watcher thread: not at once
        _kill_from_outside(sig)  # stopping: counted
        _wait_for(lambda: policy.received[sig.name] == 2, WAIT_S)
    assert policy.received[sig.name] == 2
    assert signal.getsignal(sig) == before
    assert sig not in signal.pthread_sigmask(signal.SIG_BLOCK, set())


def test_a_write_to_a_closed_pipe_is_no_stop():
    r, w = os.pipe()
    os.close(r)
    with RunSignals() as policy:
        with pytest.raises(BrokenPipeError):
            os.write(w, b"x")  # the kernel's SIGPIPE to this thread: blocked, the write fails with EPIPE
    os.close(w)
    assert not policy.stopping and not policy.received


def test_hold_counts_and_never_raises():
    with RunSignals() as policy:
        policy.hold()
        for _ in range(50):
            os.kill(os.getpid(), signal.SIGTERM)
    assert policy.received["SIGTERM"] >= 1  # a storm may coalesce into fewer deliveries


def test_a_signal_inside_a_run_stacks_unwinding_is_counted_and_every_step_runs():
    steps = []
    with RunSignals() as policy, RunStack() as stack:
        stack.callback(steps.append, "last")
        stack.callback(lambda: (os.kill(os.getpid(), signal.SIGTERM), steps.append("first")))
    assert steps == ["first", "last"] and policy.received == {"SIGTERM": 1}


def _wait_for(condition, timeout: float) -> None:
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            raise AssertionError("not within the wait")
        time.sleep(0.001)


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
