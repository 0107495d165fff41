"""A stopped run says so (issue 22, item 4): its Table 4 row is "STOPPED at t = ... s (check)", never
indices; a run stopped by overruns carries the hint in its one stop line; metrics.json's lateness
histogram counts the record's own lateness column."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from rig.config import DEFAULT_CONFIG
from rig.experiment.lateness import edges_us, histogram
from rig.experiment.table4 import header
from rig.runlog import StopReason, read_samples
from rig.runlog.export import RECORD
from rig.runlog.record import RecordFollower

CODE = "import sys; from rig.cli import main; sys.exit(main(sys.argv[1:]))"
WAIT_S = 60.0  # bound on every wait for another process (imports, configure on a loaded machine)


def _rig(*argv: str, timeout: float = 180) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", CODE, *argv], capture_output=True, text=True,
                          timeout=timeout, stdin=subprocess.DEVNULL)


def _folder(out: Path) -> Path:
    (folder,) = out.iterdir()
    return folder


def _counts_by_numpy(late: np.ndarray, edges: list[float]) -> list[int]:
    """np.histogram over the same bins, the first and last open (an implementation of its own)."""
    return np.histogram(late, bins=[-np.inf, *edges, np.inf])[0].tolist()


def test_a_run_stopped_by_a_fault_prints_stopped_instead_of_its_row(tmp_path):
    out = tmp_path / "runs"
    done = _rig("run", "--controller", "nom", "--duration", "0.3", "--out", str(out),
                "--fault", "silent:node=joint2,after=0.1")
    assert done.returncode == 1, done.stderr
    stop = json.loads((_folder(out) / "stop.json").read_text())
    assert stop["check"] == "frames_missing"
    rows = done.stdout.splitlines()
    assert rows[-1] == f"Nominal  STOPPED at t = {stop['t']:.3f} s (frames_missing)"
    assert rows[-2] == header(paper=False)  # the header above it, and no row of indices
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "check frames_missing" in lines[0]
    assert "rig doctor" not in lines[0]  # the hint is for overruns only: a silent node is no machine's doing


def test_rig_compare_stops_at_the_first_stopped_run_and_says_so_in_its_table(tmp_path):
    cfg = yaml.safe_load(DEFAULT_CONFIG.read_text(encoding="utf-8"))
    cfg["faults"] = [{"kind": "silent", "node": "joint2", "after": 0.05}]
    path = tmp_path / "faulty.yaml"
    path.write_text(yaml.safe_dump(cfg))
    done = _rig("compare", "--config", str(path), "--duration", "0.2", "--out", str(tmp_path / "runs"))
    assert done.returncode == 1
    table = done.stdout.split("Table 4", 1)[1].splitlines()
    stopped = [row for row in table if "STOPPED" in row]
    assert len(stopped) == 1 and stopped[0].startswith("Nominal  STOPPED at t = ")  # nom runs first
    assert stopped[0].endswith(" s (frames_missing)")
    assert len(done.stderr.strip().splitlines()) == 1 and "did not complete" in done.stderr


def _late(*args: float) -> np.ndarray:
    return np.array(args, dtype=float)


def test_the_bins_hold_the_window_and_the_period_and_go_to_a_hundred_periods():
    edges = edges_us(1e-3, 0.8)
    assert edges[0] == 1.0 and 800.0 in edges and 1000.0 in edges and edges[-1] >= 100 * 1000.0
    ratios = np.diff(np.log10(edges))
    assert ratios.max() <= 0.25 + 1e-3  # no bin wider than a quarter decade
    h = histogram(_late(0.0, 0.4, 1.0, 799.9, 800.0, 800.1, 1e9, np.nan), 1e-3, 0.8)
    counts, window = h["counts"], edges.index(800.0) + 1  # counts[i] starts at edges[i - 1]
    assert len(counts) == len(edges) + 1 and sum(counts) == 7  # the NaN is no cycle's lateness
    assert counts[0] == 2 and counts[1] == 1  # below 1 µs (a lockstep run's zeros); 1 µs is the next bin's
    assert sum(counts[window:]) == 3  # from the window up: the overruns (800.0 itself is at the edge)
    assert counts[-1] == 1  # past a hundred periods, the open last bin


def test_the_overrun_hint_is_on_the_stop_line_of_an_overrun_only():
    from rig.experiment.stopped import line, summary

    late = StopReason(False, "3 consecutive cycles began late", cycle=7, t=0.007, check="loop_overrun",
                      value=3, limit=3)
    said = line(late)
    assert said.startswith(late.line() + "; ") and "`rig doctor`" in said and "--realtime" in said
    assert "\n" not in said
    assert summary(late) == "STOPPED at t = 0.007 s (loop_overrun)"
    assert summary(StopReason(False, "stopped before the loop ran (sigint)", check="sigint")) == \
        "STOPPED before the first cycle (sigint)"


def _rows_or_end(proc: subprocess.Popen, out: Path, rows: int) -> bool:
    """True once the run's record holds more than `rows` rows; False if the run ended first."""
    end = time.monotonic() + WAIT_S
    followers: dict[Path, RecordFollower] = {}
    while time.monotonic() < end:
        if proc.poll() is not None:
            return False
        for record in out.glob(f"*/{RECORD}"):
            follower = followers.setdefault(record, RecordFollower(record))
            follower.poll()
            if follower.rows > rows:
                return True
        time.sleep(0.02)
    raise AssertionError(f"the host wrote no {rows} rows within {WAIT_S} s")


@pytest.mark.skipif(not hasattr(signal, "SIGSTOP"), reason="SIGSTOP is POSIX")
def test_a_wall_clock_run_stopped_by_overruns_says_so_with_the_hint(tmp_path, sim_server):
    """`rig run --backend rig` against `rig sim-serve` (serial over TCP), at 200 Hz with one late cycle
    allowed; the host is stopped (SIGSTOP) for 30 ms mid-run, 6 periods: whatever the machine's speed, the
    cycle after it begins late (if a loaded machine made one late before, that trips the same way). Not
    longer: a gap over the estimator's max_gap (0.1 s) stops the run as a stall before the overrun check."""
    data = yaml.safe_load(DEFAULT_CONFIG.read_text(encoding="utf-8"))
    data["timing"]["rate_hz"] = 200.0
    data["safety"].update(overrun_cycles=1, overrun_window=[1, 10])
    for joint in data["joints"]:
        joint["motor"]["watchdog_s"] = 0.2  # more than the 5 missing cycles (25 ms) the host may be blind
    served = tmp_path / "serve.yaml"
    served.write_text(yaml.safe_dump(data))
    host_cfg = tmp_path / "host.yaml"
    # sync watchdogs: the drives keep to SYNC periods, so the stall is the host's overrun, not their trip
    sim_server("--attach", "serial", "--line", "tcp", "--watchdog", "sync", "--config", str(served),
               "--write-config", str(host_cfg))  # returns at its '# running' line; stopped at teardown
    host = None
    out = tmp_path / "runs"
    try:
        host = subprocess.Popen([sys.executable, "-c", CODE, "run", "--backend", "rig", "--config",
                                 str(host_cfg), "--controller", "nom", "--duration", "20", "--out", str(out)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL,
                                text=True)
        if _rows_or_end(host, out, 40):
            host.send_signal(signal.SIGSTOP)
            time.sleep(0.03)  # makes the stall (6 periods); no wait for a state
            host.send_signal(signal.SIGCONT)
        stdout, stderr = host.communicate(timeout=WAIT_S)
    finally:
        if host is not None and host.poll() is None:
            host.kill()
            host.communicate(timeout=WAIT_S)
    assert host.returncode == 1, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert "check loop_overrun" in lines[0] and "`rig doctor`" in lines[0] and "--realtime" in lines[0]
    assert stdout.splitlines()[-1].startswith("Nominal  STOPPED at t = ")
    assert stdout.splitlines()[-1].endswith(" s (loop_overrun)")
    folder = _folder(out)
    metrics = json.loads((folder / "metrics.json").read_text())
    late = read_samples(folder / "samples.csv")["late_us"]
    assert len(late) == metrics["cycles"] > 0
    hist = metrics["late_us_histogram"]
    assert hist["edges_us"] == edges_us(1 / 200.0, data["timing"]["deadline_fraction"])
    assert hist["counts"] == _counts_by_numpy(late, hist["edges_us"])
    assert sum(hist["counts"][1:]) > 0  # a wall-clock run: not every cycle began within 1 µs of its slot
