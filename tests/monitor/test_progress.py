"""Progress bars: Rich's on a terminal (a real pty), nothing at all on a pipe or a file."""

from __future__ import annotations

import io
import os
import select
import subprocess
import sys
import time

from rig.experiment.progress import ProgressBar

TIMEOUT_S = 60.0


def _drain(fd: int) -> bytes:
    out = b""
    while select.select([fd], [], [], 0.2)[0]:
        try:
            chunk = os.read(fd, 65536)
        except OSError:  # the pty's other end closed
            break
        if not chunk:
            break
        out += chunk
    return out


def test_a_terminal_gets_a_rich_bar_that_ends_at_its_total():
    master, slave = os.openpty()
    try:
        with os.fdopen(slave, "w", closefd=True) as tty:
            bar = ProgressBar("fs1", stream=tty)
            for k in range(1, 302):
                bar(k, 301)
            tty.flush()
            text = _drain(master).decode("utf-8", "replace")
    finally:
        os.close(master)
    assert "fs1" in text and "301/301" in text  # Rich's MofN column, drawn once the run completed
    assert "\x1b[" in text  # drawn with terminal control sequences: a terminal's bar


def test_a_pipe_or_file_gets_nothing():
    stream = io.StringIO()  # not a tty
    bar = ProgressBar("fs1", stream=stream)
    for k in range(1, 302):
        bar(k, 301)
    bar.finish()
    assert stream.getvalue() == ""


def test_rig_run_into_a_pipe_keeps_stderr_clean(tmp_path):
    """stdout and stderr both pipes: the run's output is its result lines only, no bar residue."""
    code = "import sys; from rig.cli import main; sys.exit(main(sys.argv[1:]))"
    done = subprocess.run([sys.executable, "-c", code, "run", "--duration", "0.05", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=TIMEOUT_S, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""
    assert done.stdout.startswith("run folder: ") and "\r" not in done.stdout and "\x1b" not in done.stdout


def test_a_bar_stopped_short_is_closed_by_finish():
    master, slave = os.openpty()
    try:
        with os.fdopen(slave, "w", closefd=True) as tty:
            bar = ProgressBar("nom", stream=tty)
            bar(10, 301)
            time.sleep(0.01)
            bar.finish()
            bar(11, 301)  # after finish: ignored, no second bar
            tty.flush()
            text = _drain(master).decode("utf-8", "replace")
    finally:
        os.close(master)
    assert "10/301" in text and "11/301" not in text
