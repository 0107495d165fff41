"""`--realtime PRIO`: SCHED_FIFO when the process may; one clear line and nothing touched when not."""

import os
import resource
import shlex
import shutil
import subprocess
import sys

import pytest

CODE = "import sys; from rig.cli import main; sys.exit(main(sys.argv[1:]))"
PROBE = ("import os; from rig.realtime import enter_realtime; print(enter_realtime(3)); "
         "print(os.sched_getscheduler(0) == os.SCHED_FIFO, os.sched_getparam(0).sched_priority)")

pytestmark = pytest.mark.skipif(not hasattr(os, "sched_setscheduler"), reason="SCHED_FIFO is Linux only")


def _without_realtime(argv: list[str]) -> tuple[list[str], object]:
    """argv run so that SCHED_FIFO is refused: root loses CAP_SYS_NICE (capsh), a user its rtprio limit."""
    if os.geteuid() == 0:
        if shutil.which("capsh") is None:
            pytest.skip("running as root without capsh: no way to take CAP_SYS_NICE away here")
        return ["capsh", "--drop=cap_sys_nice", "--", "-c", shlex.join(argv)], None
    return argv, lambda: resource.setrlimit(resource.RLIMIT_RTPRIO, (0, 0))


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
    assert said == "scheduling: SCHED_FIFO priority 3"
    assert state == "True 3"  # what the kernel reports for the process, not only what we printed


@pytest.mark.parametrize("value", ["0", "100", "fast"])
def test_a_priority_outside_fifo_range_is_refused_at_parsing(value, tmp_path):
    done = subprocess.run([sys.executable, "-c", CODE, "run", "--realtime", value, "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
    assert done.returncode == 2
    assert "--realtime" in done.stderr and "Traceback" not in done.stderr
