"""SIGTERM or SIGINT while a run starts up: one line, a stop.json once the folder exists, no traceback;
SIGINT works even when the process was started with SIGINT ignored (as `cmd &` in a script does)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

WAIT_S = 60.0  # bound on any wait for the child (a loaded machine, imports)


def _start(out: Path, ignore_sigint: bool) -> subprocess.Popen:
    code = ("import signal, sys\n"
            + ("signal.signal(signal.SIGINT, signal.SIG_IGN)\n" if ignore_sigint else "")
            + "from rig.cli import main\nsys.exit(main(sys.argv[1:]))")
    return subprocess.Popen([sys.executable, "-c", code, "run", "--controller", "nom", "--duration", "30",
                             "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            stdin=subprocess.DEVNULL)


def _wait_for_folder(proc: subprocess.Popen, out: Path) -> Path:
    end = time.monotonic() + WAIT_S
    while time.monotonic() < end:
        assert proc.poll() is None, proc.communicate()
        folders = [p for p in out.glob("*") if (p / "meta.yaml").exists()]
        if folders:
            return folders[0]
        time.sleep(0.005)
    proc.kill()
    raise AssertionError("no run folder within the wait")


@pytest.mark.parametrize("sig, check", [(signal.SIGTERM, "sigterm"), (signal.SIGINT, "sigint")])
def test_a_signal_right_after_the_folder_appears_ends_in_one_line(tmp_path, sig, check):
    proc = _start(tmp_path, ignore_sigint=sig == signal.SIGINT)  # SIGINT inherited as ignored
    folder = _wait_for_folder(proc, tmp_path)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=WAIT_S)
    err = err.decode()
    assert "Traceback" not in err, err
    assert proc.returncode == 1, err
    stopped = [line for line in err.splitlines() if line.startswith("rig run: stopped:")]
    assert len(stopped) == 1, err
    stop = json.loads((folder / "stop.json").read_text())
    assert stop["check"] == check and not stop["ok"]
