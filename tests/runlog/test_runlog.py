"""Run folders: samples survive a crash, the reader tolerates a torn line, the .mat reads back."""

import json
import os
import select
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
import yaml
from scipy.io import loadmat

from rig.loading import load_config
from rig.runlog import RunFolder, SampleWriter, StopReason, read_samples


def test_samples_round_trip_bit_for_bit(tmp_path):
    rng = np.random.default_rng(1)
    data = rng.normal(size=(50, 3)) * 10.0 ** rng.integers(-9, 3, size=(50, 3))
    with SampleWriter(tmp_path / "s.csv", ["a", "b", "c"]) as w:
        for row in data:
            w.write(row)
        w.write([np.nan, 1.0, -0.0])
    cols = read_samples(tmp_path / "s.csv")
    np.testing.assert_array_equal(cols["a"][:50], data[:, 0])  # repr() round-trips doubles exactly
    assert np.isnan(cols["a"][50])


def test_arrays_in_a_row_fill_consecutive_columns_exactly_as_their_values_would(tmp_path):
    q = np.array([0.1, -2.5e-7, 3.0])
    cols = ["k", "q1", "q2", "q3", "a", "b", "ok", "x"]
    with SampleWriter(tmp_path / "whole.csv", cols) as w:
        w.write([7, q, (0.5, np.float64(1) / 3), np.bool_(True), [np.nan]])
    with SampleWriter(tmp_path / "flat.csv", cols) as w:
        w.write([7.0, *q.tolist(), 0.5, 1 / 3, 1.0, np.nan])
    assert (tmp_path / "whole.csv").read_text() == (tmp_path / "flat.csv").read_text()
    assert (tmp_path / "whole.csv").read_text().splitlines()[1].startswith("7.0,0.1,-2.5e-07,3.0,0.5,")


def test_row_of_wrong_width_is_refused(tmp_path):
    with SampleWriter(tmp_path / "s.csv", ["a", "b"]) as w, pytest.raises(ValueError, match="header"):
        w.write([1.0])


def test_torn_last_line_is_dropped_but_a_bad_middle_line_is_an_error(tmp_path):
    p = tmp_path / "s.csv"
    p.write_text("t,x\n0.0,1.0\n0.001,2.0\n0.002,3")
    cols = read_samples(p)
    assert cols["t"].tolist() == [0.0, 0.001]
    p.write_text("t,x\n0.0,1.0\n0.001\n0.002,3.0\n")
    with pytest.raises(ValueError, match="line 3"):
        read_samples(p)
    p.write_text("t,x\n0.0,1.0\n0.001,2.0 # a note\n")  # no comment syntax: not a number
    with pytest.raises(ValueError, match="line 3 is not numeric"):
        read_samples(p)


def test_folder_files_read_back(tmp_path):
    cfg = load_config()
    run = RunFolder.create(tmp_path, "fs1")
    assert run.path.parent == tmp_path and run.path.name.endswith("-fs1")
    assert RunFolder.create(tmp_path, "fs1").path != run.path  # never reuses a folder
    run.write_meta(cfg, seed=7, controller="fs1")
    with run.samples(["t", "q1"]) as w:
        for k in range(5):
            w.write([k * 1e-3, 0.1 * k])
    run.write_mat()
    run.write_metrics({"L2_rad": 0.01})
    run.write_stop(StopReason(False, "joint 2 velocity limit", cycle=12, t=0.012, check="velocity", value=3.2,
                              limit=3.0))
    meta = yaml.safe_load(run.file("meta.yaml").read_text())
    assert meta["seed"] == 7 and meta["config"]["control"]["p"] == 2.5 and "numpy" in meta["versions"]
    mat = loadmat(run.file("samples.mat"))
    np.testing.assert_allclose(mat["q1"].ravel(), [0.0, 0.1, 0.2, 0.30000000000000004, 0.4])
    stop = json.loads(run.file("stop.json").read_text())
    assert stop["message"] == (
        "joint 2 velocity limit (check velocity, value 3.2, limit 3, cycle 12, t = 0.0120 s)"
    )


def _count_up_to(proc: subprocess.Popen, target: int, deadline: float) -> int:
    """The last number the child printed, once it is >= target; fails clearly if it dies or stalls.

    select with a deadline, not readline(): a child that hangs must not hang the test, and one that dies
    must say so (readline() would return "" and int("") fail with no word about the child).
    """
    fd, buf, last = proc.stdout.fileno(), b"", -1
    while last < target:
        left = deadline - time.monotonic()
        assert left > 0, f"the child printed up to {last}, not {target}, before the deadline"
        if not select.select([fd], [], [], left)[0]:
            continue
        chunk = os.read(fd, 4096)
        assert chunk, f"the child exited (code {proc.wait(timeout=10)}) after printing up to {last}"
        *lines, buf = (buf + chunk).split(b"\n")
        if lines:
            last = int(lines[-1])
    return last


def test_a_child_that_dies_early_is_named_not_parsed():
    proc = subprocess.Popen([sys.executable, "-c", "print(3)"], stdout=subprocess.PIPE)
    with pytest.raises(AssertionError, match=r"the child exited \(code 0\) after printing up to 3"):
        _count_up_to(proc, 200, deadline=time.monotonic() + 20)


@pytest.mark.skipif(sys.platform == "win32", reason="SIGKILL is POSIX")
def test_sigkill_keeps_every_completed_row(tmp_path):
    path = tmp_path / "s.csv"
    script = textwrap.dedent(
        f"""
        import sys, time
        from rig.runlog import SampleWriter
        w = SampleWriter(__import__('pathlib').Path({str(path)!r}), ["k", "x"])
        k = 0
        while True:
            w.write([k, k * 0.5])
            print(k, flush=True)
            k += 1
            time.sleep(0.0005)
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE)
    try:
        last = _count_up_to(proc, 200, deadline=time.monotonic() + 20)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait(timeout=10)
    assert last >= 200
    cols = read_samples(path)
    # Every row the child announced (it prints after the flush) is on disk, in order.
    n = len(cols["k"])
    assert n >= last + 1
    assert cols["k"].tolist() == list(range(n))
