"""`rig monitor` once in a real terminal: tmux runs it beside a growing run folder and the pane is read."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

TMUX = shutil.which("tmux")
pytestmark = pytest.mark.skipif(TMUX is None, reason="tmux is not installed: the real-terminal check needs "
                                                     "it")
TIMEOUT_S = 60.0  # the monitor's first draw on this shared machine; it redraws every 0.25 s after that


class Tmux:
    """One detached session on a socket of its own, so no other tmux session is touched."""

    def __init__(self, name: str, command: list[str], cwd: Path) -> None:
        self.base = [TMUX, "-L", f"rig-monitor-test-{os.getpid()}"]
        self.name = name
        subprocess.run([*self.base, "new-session", "-d", "-s", name, "-x", "200", "-y", "60",
                        "-c", str(cwd), *command], check=True, timeout=30)

    def screen(self) -> str:
        done = subprocess.run([*self.base, "capture-pane", "-p", "-t", self.name], capture_output=True,
                              text=True, timeout=30, check=False)
        return done.stdout

    def wait_for(self, *texts: str) -> str:
        """The pane once it shows every one of texts (the first draws may be at tmux's default size)."""
        end = time.monotonic() + TIMEOUT_S
        screen = ""
        while time.monotonic() < end:
            screen = self.screen()
            if all(t in screen for t in texts):
                return screen
            time.sleep(0.2)
        raise AssertionError(f"{texts!r} never all appeared in the pane:\n{screen}")

    def keys(self, *keys: str) -> None:
        subprocess.run([*self.base, "send-keys", "-t", self.name, *keys], check=True, timeout=30)

    def alive(self) -> bool:
        return subprocess.run([*self.base, "has-session", "-t", self.name], capture_output=True,
                              timeout=30, check=False).returncode == 0

    def close(self) -> None:
        subprocess.run([*self.base, "kill-server"], capture_output=True, timeout=30, check=False)


def test_the_dashboard_in_a_real_terminal_follows_the_run_to_its_trip(fault_run, replay):
    r = replay(fault_run)
    r.upto(60)
    rig = Path(sys.executable).parent / "rig"
    # COLUMNS/LINES in the environment (pytest's terminal may set them) would override the pane's size
    tmux = Tmux("monitor", ["env", "-u", "COLUMNS", "-u", "LINES", str(rig), "monitor", str(r.path)], r.path)
    try:
        tmux.wait_for("cycle 59 ", "RUNNING", "joint1", "Fx", "operational")
        r.finish()
        screen = tmux.wait_for("TRIPPED", "overcurrent")
        assert "FAULT frame: joint2 (node 2) fault OVERCURRENT" in screen
        tmux.keys("q")
        end = time.monotonic() + TIMEOUT_S
        while tmux.alive() and time.monotonic() < end:  # q quits: the pane's command ends, the session too
            time.sleep(0.1)
        assert not tmux.alive()
    finally:
        tmux.close()
