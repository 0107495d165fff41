"""Stops that no supervisor check sees still name a check (issue 23 item 11), in a HIL pair of real
processes (`rig sim-serve --attach slcan` and `rig run --backend rig`): a host stopped (SIGSTOP) longer
than its drives' watchdog stops with loop_stalled, saying the watchdogs braked them; a server killed
mid-run stops the host with bus_lost, in one line, without a second one about the safe state."""

from __future__ import annotations

import importlib.util
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

_BENCH = Path(__file__).parents[2] / "bench" / "signals.py"
_SPEC = importlib.util.spec_from_file_location("bench_signals", _BENCH)
bench = sys.modules.get("bench_signals") or importlib.util.module_from_spec(_SPEC)
if "bench_signals" not in sys.modules:
    sys.modules["bench_signals"] = bench  # dataclasses look their module up
    _SPEC.loader.exec_module(bench)  # the HIL pair and the run's phases, shared with the measure

# The stall: the host's max_gap is 20 periods (0.4 s at the pair's 50 Hz) and its drives' watchdog_s
# 0.5 s; stopped 1 s, it comes back past both however late the machine resumes it.
STALL_S = 1.0


def _finish(proc: subprocess.Popen) -> tuple[int, str]:
    _, err = proc.communicate(timeout=bench.WAIT_S)
    return proc.returncode, err.decode()


def test_a_host_stopped_past_the_watchdog_stops_with_loop_stalled(tmp_path):
    with bench.hil_pair(tmp_path) as (host_cfg, _):
        out = tmp_path / "runs"
        out.mkdir()
        proc = bench.start_run(out, host_cfg, "rig")
        folder = bench.wait_phase(proc, out, "loop")
        proc.send_signal(signal.SIGSTOP)
        time.sleep(STALL_S)  # the stall itself (what is tested), not a wait for the other process
        proc.send_signal(signal.SIGCONT)
        code, err = _finish(proc)
    stop = json.loads((folder / "stop.json").read_text())
    assert code == 1 and stop["check"] == "loop_stalled", (stop, err)
    assert "watchdogs have braked and disabled them" in stop["message"]
    assert stop["value"] > stop["limit"] == 0.4  # the gap the host saw (the stop lands inside a cycle)
    assert "Traceback" not in err


def test_a_server_killed_mid_run_stops_the_host_with_bus_lost(tmp_path):
    with bench.hil_pair(tmp_path) as (host_cfg, server):
        out = tmp_path / "runs"
        out.mkdir()
        proc = bench.start_run(out, host_cfg, "rig")
        folder = bench.wait_phase(proc, out, "loop")
        server.kill()
        server.communicate(timeout=bench.WAIT_S)
        code, err = _finish(proc)
    stop = json.loads((folder / "stop.json").read_text())
    assert code == 1 and stop["check"] == "bus_lost", (stop, err)
    assert "their watchdogs brake and disable them" in stop["message"]
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rig run: stopped: the bus was lost"), err
