"""`rig run` as its own process: killed with SIGKILL it keeps every cycle it completed; stopped by a
double Ctrl-C or by `e` + Enter on its terminal it exits 1 with one line naming the check."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from rig.cli import main
from rig.runlog import RunFolder, read_samples
from rig.runlog.export import RECORD
from rig.runlog.record import RecordFollower, read_record

START_WAIT_S = 60.0  # bound on waiting for the run to get going (a loaded machine, imports, configure)
EXIT_WAIT_S = 30.0
LINES = 300  # cycles written before the test acts


def _start(out: Path, **kw) -> subprocess.Popen:
    code = "import sys; from rig.cli import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.Popen([sys.executable, "-c", code, "run", "--controller", "nom", "--duration", "20",
                             "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kw)


def _wait_for_rows(proc: subprocess.Popen, out: Path, rows: int) -> Path:
    """The run's folder once its record holds more than `rows` committed rows."""
    end = time.monotonic() + START_WAIT_S
    followers: dict[Path, RecordFollower] = {}
    while time.monotonic() < end:
        assert proc.poll() is None, proc.communicate()
        for record in out.glob(f"*/{RECORD}"):
            follower = followers.setdefault(record, RecordFollower(record))
            follower.poll()
            if follower.rows > rows:
                return record.parent
        time.sleep(0.05)
    proc.kill()
    raise AssertionError(f"no {rows} rows within {START_WAIT_S} s")


def test_sigkill_mid_run_leaves_every_completed_cycle(tmp_path, capsys):
    proc = _start(tmp_path, stdin=subprocess.DEVNULL)
    folder = _wait_for_rows(proc, tmp_path, LINES)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=EXIT_WAIT_S)
    assert not (folder / RunFolder.STOP).exists()  # it never got to say why: it was killed
    rows = read_record(folder / RECORD).data
    n = len(rows)
    assert n >= LINES
    # `rig export` makes the CSV (and .mat) of the killed run: every committed row, none torn
    assert main(["export", str(folder)]) == 0
    cols = read_samples(folder / RunFolder.SAMPLES)
    np.testing.assert_array_equal(cols["cycle"], np.arange(n))  # no gap, no duplicate: each row whole
    assert np.all(np.isfinite(cols["q1"]))
    assert (folder / RunFolder.MAT).is_file()
    # the bus trace holds every completed cycle's frames: its SYNCs (id 0x080, sent) are at least the rows
    trace = (folder / RunFolder.TRACE).read_text().splitlines()
    syncs = [line for line in trace if " 080#" in line and line.endswith(" T")]
    assert len(syncs) >= n, (len(syncs), n)


def test_double_ctrl_c_stops_with_one_line_and_exit_1(tmp_path):
    proc = _start(tmp_path, stdin=subprocess.DEVNULL)
    folder = _wait_for_rows(proc, tmp_path, LINES)
    proc.send_signal(signal.SIGINT)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=EXIT_WAIT_S)
    err = err.decode()
    assert proc.returncode == 1, err
    lines = [line for line in err.splitlines() if line.startswith("rig run: stopped:")]
    assert len(lines) == 1 and "interrupted by the operator (SIGINT)" in lines[0]
    assert "check sigint" in lines[0] and "cycle" in lines[0] and "Traceback" not in err
    stop = json.loads((folder / RunFolder.STOP).read_text())
    assert stop["check"] == "sigint" and stop["message"] in lines[0]
    assert len(read_samples(folder / RunFolder.SAMPLES)["cycle"]) >= LINES


def test_e_and_enter_on_the_terminal_is_an_emergency_stop(tmp_path):
    master, slave = os.openpty()
    try:
        proc = _start(tmp_path, stdin=slave)
        folder = _wait_for_rows(proc, tmp_path, LINES)
        os.write(master, b"e\n")
        _, err = proc.communicate(timeout=EXIT_WAIT_S)
    finally:
        os.close(master)
        os.close(slave)
    err = err.decode()
    assert proc.returncode == 1, err
    assert "emergency stop by the operator ('e' + Enter on stdin)" in err and "check operator_estop" in err
    assert json.loads((folder / RunFolder.STOP).read_text())["check"] == "operator_estop"


def test_rig_run_fault_option_trips_and_exits_1(tmp_path, capsys):
    from rig.cli import main

    code = main(["run", "--controller", "nom", "--duration", "0.3", "--out", str(tmp_path),
                 "--fault", "drive_fault:node=joint2,after=0.1"])
    err = capsys.readouterr().err
    assert code == 1
    (line,) = [x for x in err.splitlines() if x.startswith("rig run: stopped:")]
    assert "joint2 (node 2) fault OVERCURRENT" in line and "check node_fault" in line and "cycle 99" in line


def test_a_bad_fault_option_is_refused_before_anything_runs(tmp_path, capsys):
    from rig.cli import main

    assert main(["run", "--out", str(tmp_path), "--fault", "silent:node=joint7"]) == 2
    assert "faults.0 (silent).node: node 'joint7' is not configured" in capsys.readouterr().err
    assert main(["run", "--backend", "rig", "--out", str(tmp_path), "--fault", "bus_off"]) == 2
    assert "simulated rig only" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())  # no run folder: nothing started


def test_faults_from_the_yaml_are_refused_on_the_real_rig(tmp_path):
    import pytest

    from rig.config import ConfigError
    from rig.experiment.runner import run_experiment
    from rig.loading import load_config, with_faults

    cfg = with_faults(load_config(), ["bus_off"])
    with pytest.raises(ConfigError, match="simulated rig only"):
        run_experiment(cfg, backend="rig", out=tmp_path)
    with pytest.raises(ConfigError, match="serial link"):  # the embedded sim has no serial line to corrupt
        run_experiment(with_faults(load_config(), ["corrupt:rate=0.01"]), backend="sim", out=tmp_path)
    assert not list(tmp_path.iterdir())
