"""rig runs prune (issue 25 item 4): by count or age, a dry run unless --yes, only run folders, never a
run still going."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

from rig.cli import main

DAY = 86400.0


def _run_folder(base, name: str, age_s: float, *, pid: int | None = None, stopped: bool = True):
    folder = base / name
    folder.mkdir(parents=True)
    (folder / "samples.bin").write_bytes(b"\0" * 1000)
    meta = folder / "meta.yaml"
    meta.write_text(f"created: x\npid: {pid if pid is not None else 999999999}\n")
    if stopped:
        (folder / "stop.json").write_text('{"ok": true}')
    then = time.time() - age_s
    os.utime(meta, (then, then))
    return folder


@pytest.fixture
def base(tmp_path):
    runs = tmp_path / "runs"
    for i in range(5):  # run0 the newest, run4 four days old
        _run_folder(runs, f"run{i}", i * DAY + 60)
    (runs / "mine").mkdir()  # not a run folder
    (runs / "mine" / "notes.txt").write_text("keep me")
    (runs / "summary.csv").write_text("a file")
    return runs


def _left(base) -> set[str]:
    return {p.name for p in base.iterdir()}


def test_a_dry_run_lists_and_removes_nothing(base, capsys):
    assert main(["runs", "prune", "--out", str(base), "--keep", "2"]) == 0
    out = capsys.readouterr().out
    assert [line.split()[2].rsplit("/", 1)[1] for line in out.splitlines()[:-1]] == ["run2", "run3", "run4"]
    assert "3 run folder(s)" in out and "--yes" in out
    assert _left(base) == {"run0", "run1", "run2", "run3", "run4", "mine", "summary.csv"}


def test_keep_removes_all_but_the_newest(base, capsys):
    assert main(["runs", "prune", "--out", str(base), "--keep", "2", "--yes"]) == 0
    assert _left(base) == {"run0", "run1", "mine", "summary.csv"}
    assert "removed 3 run folder(s)" in capsys.readouterr().out


def test_older_than_removes_by_age_and_both_must_hold_together(base, capsys):
    assert main(["runs", "prune", "--out", str(base), "--older-than", "3d", "--yes"]) == 0
    assert _left(base) == {"run0", "run1", "run2", "mine", "summary.csv"}  # run3 is 3 days + 60 s old
    # beyond the newest one, and older than 36 h: run2 only (run1, a day old, is young enough)
    assert main(["runs", "prune", "--out", str(base), "--older-than", "36h", "--keep", "1", "--yes"]) == 0
    assert _left(base) == {"run0", "run1", "mine", "summary.csv"}


def test_a_run_still_going_stays(tmp_path, capsys):
    runs = tmp_path / "runs"
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        _run_folder(runs, "live", 3 * DAY, pid=live.pid, stopped=False)
        _run_folder(runs, "killed", 3 * DAY, stopped=False)  # no stop.json, its process gone
        assert main(["runs", "prune", "--out", str(runs), "--older-than", "1d", "--yes"]) == 0
        assert _left(runs) == {"live"}
    finally:
        live.kill()
        live.wait(timeout=10)


@pytest.mark.parametrize(("argv", "fragment"), [
    (["runs", "prune"], "say which runs to remove"),
    (["runs", "prune", "--older-than", "7 days"], "argument --older-than: '7 days' is not an age"),
    (["runs", "prune", "--keep", "0"], "argument --keep: 0 must be at least 1"),
    (["runs", "prune", "--out", "nowhere", "--keep", "1"], "no runs folder at nowhere"),
])
def test_bad_input_is_one_line(argv, fragment, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1
