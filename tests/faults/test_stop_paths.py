"""Every way out of a run reaches the safe state and says why: a trip, an exception, SIGINT (twice),
SIGTERM, the operator's SIGUSR1. Signals are sent from the progress callback, i.e. between two cycles
at a known cycle, so each test is exact about where the run stopped."""

from __future__ import annotations

import json
import os
import signal

import numpy as np
import pytest

from rig.control.law import VALUES
from rig.experiment.cycle import source_slice
from rig.experiment.runner import run_experiment
from rig.hal import Rig
from rig.runlog import RunFolder, read_samples

AT = 50  # the signal goes out once this many cycles are complete


def _run(cfg, tmp_path, progress=None):
    return run_experiment(cfg, controller="nom", backend="sim", out=tmp_path, exact_out=True, duration=0.3,
                          progress=progress)


def _send_at(sig):
    def progress(done, total):
        if done == AT:
            os.kill(os.getpid(), sig)

    return progress


def _rows(result) -> np.ndarray:
    return read_samples(result.folder / RunFolder.SAMPLES)["cycle"]


def test_operator_estop_by_sigusr1(run_cfg, tmp_path, captured_sim, safe_state):
    result = _run(run_cfg, tmp_path, _send_at(signal.SIGUSR1))
    assert (result.stop.check, result.stop.cycle) == ("operator_estop", AT)  # the very next cycle
    assert "emergency stop by the operator (SIGUSR1)" in result.stop.line()
    assert safe_state(captured_sim[0])[0]
    np.testing.assert_array_equal(_rows(result), np.arange(AT))
    assert signal.getsignal(signal.SIGUSR1) is signal.SIG_DFL  # put back after the run


@pytest.mark.parametrize("sig, check", [(signal.SIGINT, "sigint"), (signal.SIGTERM, "sigterm")])
def test_interrupt_and_terminate_stop_safely(run_cfg, tmp_path, captured_sim, safe_state, sig, check):
    result = _run(run_cfg, tmp_path, _send_at(sig))
    assert (result.stop.check, result.stop.cycle) == (check, AT - 1)  # raised inside cycle AT - 1's report
    assert safe_state(captured_sim[0])[0]
    np.testing.assert_array_equal(_rows(result), np.arange(AT))
    saved = json.loads((result.folder / RunFolder.STOP).read_text())
    assert saved["check"] == check and not saved["ok"]


def test_a_second_ctrl_c_during_the_safe_stop_does_not_skip_it(run_cfg, tmp_path, captured_sim, safe_state,
                                                              monkeypatch):
    original = Rig._safe_state
    calls = []

    def impatient(self):  # the operator hits Ctrl-C again just as the rig starts to stop
        calls.append(1)
        os.kill(os.getpid(), signal.SIGINT)
        original(self)

    monkeypatch.setattr(Rig, "_safe_state", impatient)
    result = _run(run_cfg, tmp_path, _send_at(signal.SIGINT))
    assert calls and result.stop.check == "sigint"
    reached, tail = safe_state(captured_sim[0])
    assert reached, tail


def test_an_exception_in_the_loop_stops_safely_and_keeps_its_traceback(run_cfg, tmp_path, captured_sim,
                                                                       safe_state, monkeypatch):
    import rig.control as control

    make = control.make_controller

    def broken(cfg):
        inner = make(cfg)

        class Broken:
            def __getattr__(self, name):
                return getattr(inner, name)

            def update_values(self, t, *args):  # what the loop calls (cycle.LoopController)
                if t >= AT * cfg.timing.period:
                    raise ZeroDivisionError("a bug in the controller")
                return inner.update_values(t, *args)

        return Broken()

    monkeypatch.setattr(control, "make_controller", broken)
    result = _run(run_cfg, tmp_path)
    assert (result.stop.check, result.stop.cycle) == ("exception", AT)
    assert "ZeroDivisionError: a bug in the controller" in result.stop.reason
    assert "ZeroDivisionError" in (result.folder / "traceback.txt").read_text()
    assert safe_state(captured_sim[0])[0]
    np.testing.assert_array_equal(_rows(result), np.arange(AT))


def test_a_non_finite_command_is_never_sent(run_cfg, tmp_path, captured_sim, safe_state, monkeypatch):
    import rig.control as control

    make = control.make_controller

    def nan_at(cfg):
        inner = make(cfg)

        class NaN:
            def __getattr__(self, name):
                return getattr(inner, name)

            def update_values(self, t, *args):  # what the loop calls (cycle.LoopController)
                out = list(inner.update_values(t, *args))
                if t >= AT * cfg.timing.period:
                    out[source_slice(VALUES, "tau").start + 1] = float("nan")
                return tuple(out)

        return NaN()

    monkeypatch.setattr(control, "make_controller", nan_at)
    result = _run(run_cfg, tmp_path)
    assert (result.stop.check, result.stop.cycle) == ("torque_command", AT)
    assert "joint2 torque command nan is not finite" in result.stop.reason
    reached, tail = safe_state(captured_sim[0])
    assert reached, tail
