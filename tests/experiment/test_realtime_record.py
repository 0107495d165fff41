"""What a run asked of the kernel and what it got, in meta.yaml and metrics.json (issue 22, item 2): the
scheduling and CPUs granted, the memory locked before activation (the record's mapping given back), or
the lock refused at activation, which stops the run before a drive is enabled."""

from __future__ import annotations

import json
import os
import resource
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import can
import pytest
import yaml

from firmware_protocol.codec import NmtCommand, decode

CODE = "import sys; from rig.cli import main; sys.exit(main(sys.argv[1:]))"
LINUX = pytest.mark.skipif(not hasattr(os, "sched_setscheduler"), reason="SCHED_FIFO is Linux only")


def _folder(out: Path) -> Path:
    (folder,) = out.iterdir()
    return folder


def _records(folder: Path) -> tuple[dict, dict]:
    meta = yaml.safe_load((folder / "meta.yaml").read_text(encoding="utf-8"))
    metrics = json.loads((folder / "metrics.json").read_text(encoding="utf-8"))
    return meta["realtime"], metrics["realtime"]


def _policy() -> str:
    """This process's policy: a child started from here inherits it (a `chrt -f` around pytest, say)."""
    return {os.SCHED_FIFO: "SCHED_FIFO", os.SCHED_RR: "SCHED_RR"}.get(os.sched_getscheduler(0), "SCHED_OTHER")


@LINUX
def test_a_plain_run_records_what_it_runs_under_and_that_nothing_was_asked(tmp_path):
    done = subprocess.run([sys.executable, "-c", CODE, "run", "--duration", "0.05", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=180, stdin=subprocess.DEVNULL)
    assert done.returncode == 0, done.stderr
    meta, metrics = _records(_folder(tmp_path))
    assert meta == metrics
    assert (meta["asked_priority"], meta["asked_cpu"], meta["asked_lock"]) == (None, None, False)
    assert meta["policy"] == _policy() and meta["cpus"] == sorted(os.sched_getaffinity(0))
    assert meta["locked"] is False and meta["refused"] is None


def _may_lock_and_fifo(priority: int) -> bool:
    if os.geteuid() == 0:
        return True
    return (resource.getrlimit(resource.RLIMIT_RTPRIO)[0] >= priority
            and resource.getrlimit(resource.RLIMIT_MEMLOCK)[0] == resource.RLIM_INFINITY)


@LINUX
def test_a_realtime_run_records_fifo_the_cpu_and_the_memory_locked(tmp_path):
    if not _may_lock_and_fifo(5):
        pytest.skip("this user may not use SCHED_FIFO 5 with locked memory")
    cpu = min(os.sched_getaffinity(0))
    done = subprocess.run([sys.executable, "-c", CODE, "run", "--realtime", "5", "--cpu", str(cpu),
                           "--duration", "0.05", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=180, stdin=subprocess.DEVNULL)
    assert done.returncode == 0, done.stderr
    meta, metrics = _records(_folder(tmp_path))
    assert meta == metrics
    assert (meta["asked_priority"], meta["asked_cpu"], meta["asked_lock"]) == (5, cpu, True)
    assert (meta["policy"], meta["priority"], meta["cpus"]) == ("SCHED_FIFO", 5, [cpu])
    assert meta["locked"] is True and meta["refused"] is None
    # the interpreter, numpy and the rig's modules alone are tens of MB: VmLck says the lock took hold
    assert meta["locked_kib"] > 10_000
    (unlocked,) = meta["unlocked"]
    assert unlocked.startswith("samples.bin ") and unlocked.endswith(" KiB")  # the record given back


REFUSED = """
import sys
from rig.experiment.runner import run_experiment
from rig.loading import load_config
from rig.realtime import RealtimeRecord
# asked for, as if the rights check had passed: the kernel refuses the lock itself at activation
result = run_experiment(load_config(None), controller="nom", out=sys.argv[1], exact_out=True, duration=0.05,
                        realtime=RealtimeRecord(None, None, True))
print(result.stop.ok, result.cycles)
"""


@LINUX
def test_a_lock_refused_at_activation_stops_the_run_before_any_drive_is_enabled(tmp_path):
    """mlockall refused although the check at start passed (the process grew past its memlock limit, a
    cgroup): the run stops with the kernel's refusal and how to grant it, and meta.yaml says so."""
    out = tmp_path / "run"
    argv = [sys.executable, "-c", REFUSED, str(out)]
    preexec = None
    if os.geteuid() == 0:
        if shutil.which("capsh") is None:
            pytest.skip("running as root without capsh: no way to take CAP_IPC_LOCK away here")
        argv = ["capsh", "--drop=cap_ipc_lock", "--", "-c",
                f"ulimit -l 8192 && exec {shlex.join(argv)}"]  # 8 MiB: far less than the process maps
    else:
        def preexec() -> None:
            hard = resource.getrlimit(resource.RLIMIT_MEMLOCK)[1]
            soft = 8 << 20 if hard == resource.RLIM_INFINITY else min(8 << 20, hard)
            resource.setrlimit(resource.RLIMIT_MEMLOCK, (soft, hard))
    done = subprocess.run(argv, capture_output=True, text=True, timeout=180, stdin=subprocess.DEVNULL,
                          preexec_fn=preexec)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["False", "0"]  # stopped, no cycle ran
    stop = json.loads((out / "stop.json").read_text(encoding="utf-8"))
    assert "mlockall refused" in stop["reason"] and "memlock unlimited" in stop["reason"]
    assert stop["cycle"] is None
    meta, metrics = _records(out)
    assert meta == metrics and meta["asked_lock"] is True and meta["locked"] is False
    assert meta["refused"] == stop["reason"]
    trace = can.LogReader(str(out / "bus.log"))
    sent = [decode(m.arbitration_id, bytes(m.data)) for m in trace if not m.is_rx]
    # nothing that arms a drive (NMT ENABLE, BRAKE_OFF), no torque but the safe stop's zero: never configured
    assert not [m for m in sent if type(m).__name__ == "NMT" and m.command in (NmtCommand.ENABLE,
                                                                                NmtCommand.BRAKE_OFF)], sent
    torques = [m for m in sent if type(m).__name__ == "TORQUE_CMD"]
    assert all((m.torque_1, m.torque_2, m.torque_3) == (0.0, 0.0, 0.0) for m in torques), sent
