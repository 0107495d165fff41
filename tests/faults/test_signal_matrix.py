"""Every catchable signal, however many and whenever, ends a run in the safe state with stop.json on disk
(issue 23 items 1 and 2): real `rig run` processes (lockstep, and a HIL pair with `rig sim-serve`) sent
each signal at a phase they are seen to reach, judged from the frames their bus.log says they sent; and
in-process runs sent each signal from inside the safe state and inside finish().

The cases are bench/signals.py's (it prints the whole signal x phase matrix for the README); here each
signal at the loop, and at start-up and in storms the signals whose paths differ: SIGHUP (the ones with
no meaning of their own), SIGUSR1 (the operator's e-stop, before and after the supervisor exists) and
SIGPIPE (taken by a watcher thread).
"""

from __future__ import annotations

import importlib.util
import json
import os
import signal
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from rig.experiment import runner
from rig.experiment.runner import run_experiment
from rig.hal import Rig
from rig.runlog import RunFolder, read_samples
from rig.safety.signals import CAUGHT

_BENCH = Path(__file__).parents[2] / "bench" / "signals.py"
_SPEC = importlib.util.spec_from_file_location("bench_signals", _BENCH)
bench = importlib.util.module_from_spec(_SPEC)
sys.modules["bench_signals"] = bench  # dataclasses look their module up
_SPEC.loader.exec_module(bench)  # the cases and the verdict, shared with the measure

JOBS = 4  # runs at once: imports dominate; more only queue on a 2-core machine


def _failed(verdicts) -> list[str]:
    return [v.line() for v in verdicts if not (v.safe and v.whole)]


def test_each_signal_mid_loop_stops_in_the_safe_state(tmp_path):
    verdicts = bench.run_cases([(sig, "loop") for sig in bench.SIGNALS], tmp_path, JOBS)
    assert not _failed(verdicts), "\n".join(_failed(verdicts))
    # one stop, by the signal, and exit 1 with its one line (nothing came after it to kill the process)
    assert all(v.code == 1 for v in verdicts), [v.line() for v in verdicts]


def test_signals_at_start_up_and_in_storms_stop_in_the_safe_state(tmp_path):
    cases = [(signal.SIGHUP, "start-up"), (signal.SIGUSR1, "start-up"), (signal.SIGPIPE, "start-up"),
             (signal.SIGUSR1, "storm"), (signal.SIGHUP, "storm"), (signal.SIGTERM, "stopping")]
    verdicts = bench.run_cases(cases, tmp_path, JOBS)
    assert not _failed(verdicts), "\n".join(_failed(verdicts))
    # A storm may outlast the run: a signal after the policy is restored (stop.json, samples.csv and
    # metrics.json written, as asserted) may take its default action; before, none can.
    assert all(v.code in (1, -signal.SIGHUP, -signal.SIGUSR1, -signal.SIGTERM) for v in verdicts)


def test_sighup_and_a_sigusr1_storm_in_a_hil_pair(tmp_path):
    """The issue's cases as found: `rig run --backend rig` beside `rig sim-serve`."""
    with bench.hil_pair(tmp_path) as (host_cfg, _):
        verdicts = [bench.case(sig, phase, tmp_path / f"hil-{phase}", host_cfg, "rig")
                    for sig, phase in ((signal.SIGHUP, "loop"), (signal.SIGUSR1, "storm"))]
    assert not _failed(verdicts), "\n".join(_failed(verdicts))


# ---- inside the safe state and finish(), in this process: exact about where the signal lands ------------

def _kill_main(sig: signal.Signals) -> None:
    """sig to the main thread itself: handled before its next bytecode, so within the phase. SIGPIPE,
    which the policy keeps blocked there, goes to the process instead (the watcher thread takes it)."""
    if sig == signal.SIGPIPE:
        os.kill(os.getpid(), sig)
    else:
        signal.pthread_kill(threading.main_thread().ident, sig)


def _run(cfg, tmp_path):
    return run_experiment(cfg, controller="nom", backend="sim", out=tmp_path, exact_out=True, duration=0.1)


@pytest.mark.parametrize("sig", CAUGHT, ids=lambda s: s.name)
def test_a_signal_during_the_safe_state_is_held(run_cfg, tmp_path, captured_sim, safe_state, monkeypatch,
                                                 sig):
    original = Rig._safe_state

    def interrupted(self):  # the signal comes as the rig starts to stop, once per call
        _kill_main(sig)
        original(self)

    monkeypatch.setattr(Rig, "_safe_state", interrupted)
    result = _run(run_cfg, tmp_path)
    assert result.stop.ok  # the run had completed: the signal came after, and changed nothing
    reached, tail = safe_state(captured_sim[0])
    assert reached, tail
    assert json.loads((result.folder / RunFolder.STOP).read_text())["ok"]
    assert signal.getsignal(sig) in (signal.SIG_DFL, signal.SIG_IGN, signal.default_int_handler)


@pytest.mark.parametrize("sig", CAUGHT, ids=lambda s: s.name)
def test_a_signal_during_finish_loses_no_file(run_cfg, tmp_path, monkeypatch, sig):
    original = runner._Loop.finish

    def interrupted(self):
        _kill_main(sig)
        return original(self)

    monkeypatch.setattr(runner._Loop, "finish", interrupted)
    result = _run(run_cfg, tmp_path)
    assert result.stop.ok and "L2_rad" in result.metrics
    assert (result.folder / RunFolder.METRICS).is_file()
    cycles = read_samples(result.folder / RunFolder.SAMPLES)["cycle"]
    np.testing.assert_array_equal(cycles, np.arange(result.cycles))
