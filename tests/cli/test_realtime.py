"""`--realtime PRIO`: SCHED_FIFO when the process may; one clear line and nothing touched when not."""

import os
import resource
import shlex
import shutil
import subprocess
import sys

import pytest

CODE = "import sys; from rig.cli import main; sys.exit(main(sys.argv[1:]))"
PROBE = ("import os; from rig.realtime import RealtimeRequest, enter_realtime; "
         "print(enter_realtime(RealtimeRequest(3, lock_memory=False)).line()); "
         "print(os.sched_getscheduler(0) == os.SCHED_FIFO, os.sched_getparam(0).sched_priority)")

pytestmark = pytest.mark.skipif(not hasattr(os, "sched_setscheduler"), reason="SCHED_FIFO is Linux only")


def _without_realtime(argv: list[str], cap: str = "cap_sys_nice") -> tuple[list[str], object]:
    """argv run so that SCHED_FIFO (cap_sys_nice) or locking memory (cap_ipc_lock) is refused: root loses the
    capability (capsh; uid 65534 cannot reach this interpreter under /root), a user its rlimit."""
    if os.geteuid() == 0:
        if shutil.which("capsh") is None:
            pytest.skip(f"running as root without capsh: no way to take {cap.upper()} away here")
        return ["capsh", f"--drop={cap}", "--", "-c", shlex.join(argv)], None
    limit = resource.RLIMIT_RTPRIO if cap == "cap_sys_nice" else resource.RLIMIT_MEMLOCK
    return argv, lambda: resource.setrlimit(limit, (0, 0))


def _may_use_fifo(priority: int) -> bool:
    return os.geteuid() == 0 or resource.getrlimit(resource.RLIMIT_RTPRIO)[0] >= priority


def test_refused_realtime_stops_before_anything_with_one_line(tmp_path):
    out = tmp_path / "runs"
    argv, preexec = _without_realtime([sys.executable, "-c", CODE, "run", "--realtime", "5", "--duration",
                                       "0.05", "--out", str(out)])
    done = subprocess.run(argv, capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL,
                          preexec_fn=preexec)
    assert done.returncode != 0
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr  # no traceback
    assert "--realtime 5: not permitted to use SCHED_FIFO" in lines[0] and "CAP_SYS_NICE" in lines[0]
    assert not out.exists()  # refused before a run folder (or a bus) was opened


def test_granted_realtime_makes_the_process_fifo_at_that_priority():
    if not _may_use_fifo(3):
        pytest.skip("this user may not use SCHED_FIFO priority 3 (no root, rtprio limit below 3)")
    done = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    said, state = done.stdout.strip().splitlines()
    assert said.startswith("scheduling: SCHED_FIFO priority 3, CPUs ")
    assert state == "True 3"  # what the kernel reports for the process, not only what we printed


@pytest.mark.parametrize("value", ["0", "100", "fast"])
def test_a_priority_outside_fifo_range_is_refused_at_parsing(value, tmp_path):
    done = subprocess.run([sys.executable, "-c", CODE, "run", "--realtime", value, "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
    assert done.returncode == 2
    assert "--realtime" in done.stderr and "Traceback" not in done.stderr


@pytest.mark.parametrize("command", [["run", "--duration", "0.05"], ["sim-serve", "--attach", "serial"]])
def test_refused_memory_lock_stops_before_anything_with_one_line(command, tmp_path):
    out = tmp_path / "runs"
    extra = ["--out", str(out)] if command[0] == "run" else []
    argv, preexec = _without_realtime([sys.executable, "-c", CODE, *command, "--realtime", "5", *extra],
                                      cap="cap_ipc_lock")
    done = subprocess.run(argv, capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL,
                          preexec_fn=preexec)
    if os.geteuid() != 0 and "SCHED_FIFO" in done.stderr:
        pytest.skip("this user may not use SCHED_FIFO at all: the lock is never reached")
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert "not permitted to lock memory" in lines[0] and "memlock unlimited" in lines[0]
    assert "connect:" not in done.stdout  # sim-serve opened no pty
    assert not out.exists()


def test_a_cpu_this_process_may_not_use_is_refused(tmp_path):
    cpu = max(os.sched_getaffinity(0)) + 1
    argv = [sys.executable, "-c", CODE, "run", "--cpu", str(cpu), "--out", str(tmp_path / "r")]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert done.returncode == 2
    assert done.stderr.strip() == f"rig run: error: --cpu {cpu}: not a CPU this process may run on " \
        f"(allowed: {','.join(map(str, sorted(os.sched_getaffinity(0))))})"
    assert not (tmp_path / "r").exists()


def test_refusal_names_each_missing_right():
    from rig.realtime import CAP_IPC_LOCK, CAP_SYS_NICE, RealtimeRequest, refusal

    inf, both = resource.RLIM_INFINITY, 1 << CAP_SYS_NICE | 1 << CAP_IPC_LOCK
    rights = dict(caps=0, rtprio=0, memlock=8 << 20, vm_kib=200_000, cpus_allowed={0, 1})
    fifo = RealtimeRequest(50)
    assert "not permitted to use SCHED_FIFO (no CAP_SYS_NICE, rtprio limit 0)" in refusal(fifo, **rights)
    assert "lock memory" in refusal(fifo, **{**rights, "rtprio": 50})  # FIFO by rlimit; memlock 8 MiB short
    assert refusal(fifo, **{**rights, "rtprio": 50, "memlock": inf}) is None
    assert refusal(fifo, **{**rights, "caps": both}) is None
    assert refusal(fifo, **{**rights, "caps": 1 << CAP_SYS_NICE, "memlock": 300_000 << 10}) is None
    assert refusal(RealtimeRequest(50, lock_memory=False), **{**rights, "caps": 1 << CAP_SYS_NICE}) is None
    assert "--cpu 2" in refusal(RealtimeRequest(cpu=2), **rights)  # pinning alone needs no right but the CPU
    assert refusal(RealtimeRequest(cpu=1), **rights) is None
    assert "outside SCHED_FIFO's 1..99" in refusal(RealtimeRequest(0), **{**rights, "caps": both})


LOCK_PROBE = """
import mmap, os
from rig.realtime import RealtimeRequest, enter_realtime, lock_memory, unlock_memory
def vmlck():
    return next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmLck"))
record = enter_realtime(RealtimeRequest(3, cpu=min(os.sched_getaffinity(0))))
big = mmap.mmap(-1, 32 << 20)  # stands for the run's record
lock_memory(record)
all_of_it = vmlck()
unlock_memory()
lock_memory(record, exclude=[("record", big)])
print(record.policy, record.priority, record.cpus == [min(os.sched_getaffinity(0))], record.locked)
print(all_of_it - vmlck(), record.unlocked)
"""


def test_granted_memory_lock_and_cpu_and_the_record_excluded():
    if not _may_use_fifo(3) or (os.geteuid() != 0 and resource.getrlimit(resource.RLIMIT_MEMLOCK)[0]
                                != resource.RLIM_INFINITY):
        pytest.skip("this user may not use SCHED_FIFO 3 with locked memory")
    done = subprocess.run([sys.executable, "-c", LOCK_PROBE], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    state, excluded = done.stdout.strip().splitlines()
    assert state == "SCHED_FIFO 3 True True"
    freed_kib, names = excluded.split(" ", 1)
    # the 32 MiB mapping was locked with the rest, then given back whole (other mappings may move a page)
    assert abs(int(freed_kib) - (32 << 10)) <= 1024
    assert names == "['record 32768 KiB']"
