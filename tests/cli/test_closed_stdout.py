"""`rig run | head -1`: a reader that goes away after the first line is no failure of the run (a real pipe,
closed by the reading end as head closes it)."""

from __future__ import annotations

import json
import subprocess
import sys

RUN_TIMEOUT_S = 600  # a 0.5 s lockstep run takes seconds; generous for a machine under load
RIG = [sys.executable, "-c", "import sys; from rig.cli import main; sys.exit(main(sys.argv[1:]))"]


def test_a_reader_gone_after_the_first_line_costs_the_run_nothing(tmp_path):
    proc = subprocess.Popen([*RIG, "run", "--duration", "0.5", "--out", str(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = proc.stdout.readline()  # "run folder: ...", printed once the run is over
    proc.stdout.close()  # head -1 exits: the table that follows meets a closed pipe
    err = proc.stderr.read()
    assert proc.wait(timeout=RUN_TIMEOUT_S) == 0, err
    assert first.startswith("run folder: ")
    assert err == ""  # no BrokenPipeError traceback, no "Exception ignored" at the interpreter's exit
    (folder,) = tmp_path.iterdir()
    assert json.loads((folder / "stop.json").read_text())["ok"] is True
    assert (folder / "metrics.json").is_file()


def test_a_pipe_closed_before_anything_is_printed_costs_the_run_nothing(tmp_path):
    proc = subprocess.Popen([*RIG, "run", "--duration", "0.5", "--out", str(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    proc.stdout.close()
    err = proc.stderr.read()
    assert proc.wait(timeout=RUN_TIMEOUT_S) == 0, err
    assert err == ""
    (folder,) = tmp_path.iterdir()
    assert json.loads((folder / "stop.json").read_text())["ok"] is True
