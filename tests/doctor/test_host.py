"""rig doctor's host checks on fake sysfs trees and status texts: each check's pass and fail path."""

import resource
from pathlib import Path

import pytest

from rig.doctor.checks import Check, Verdict, ready
from rig.doctor.host import (
    cpu_governor,
    fifo_rights,
    isolated_cores,
    kernel_preemption,
    latency_timers,
    memlock_rights,
    serial_device,
    socketcan,
)

INF = resource.RLIM_INFINITY
NO_CAPS = "Name:\tpython\nCapEff:\t0000000000000000\nVmSize:\t  204800 kB\n"
ALL_CAPS = "Name:\tpython\nCapEff:\t000001ffffffffff\nVmSize:\t  204800 kB\n"
SYS_NICE_ONLY = f"CapEff:\t{1 << 23:016x}\nVmSize:\t  204800 kB\n"


def put(root: Path, rel: str, text: str) -> None:
    p = root / rel
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text + "\n")


def test_realtime_kernel_by_sysfs_or_uname(tmp_path):
    put(tmp_path, "kernel/realtime", "1")
    assert kernel_preemption(tmp_path, "#1 SMP PREEMPT_DYNAMIC", "").verdict == Verdict.OK
    bare = tmp_path / "bare"
    bare.mkdir()
    assert kernel_preemption(bare, "#1 SMP PREEMPT_RT Tue", "").verdict == Verdict.OK


@pytest.mark.parametrize(("uname", "cmdline", "debugfs", "verdict", "says"), [
    ("#1 SMP PREEMPT_DYNAMIC Tue", "quiet preempt=none", None, Verdict.FAIL, "running none"),
    ("#1 SMP PREEMPT_DYNAMIC Tue", "quiet", "none voluntary (full) lazy", Verdict.WARN, "running full"),
    ("#1 SMP PREEMPT_DYNAMIC Tue", "preempt=full", "(voluntary) full", Verdict.FAIL, "running voluntary"),
    ("#1 SMP PREEMPT_DYNAMIC Tue", "quiet", None, Verdict.WARN, "unknown model"),
    ("#1 SMP PREEMPT Tue", "", None, Verdict.WARN, "PREEMPT (full)"),
    ("#1 SMP Tue", "", None, Verdict.FAIL, "none or voluntary"),
])
def test_a_stock_kernel_is_named_with_its_model(tmp_path, uname, cmdline, debugfs, verdict, says):
    put(tmp_path, "kernel/realtime", "0")
    if debugfs is not None:
        put(tmp_path, "kernel/debug/sched/preempt", debugfs)
    check = kernel_preemption(tmp_path, uname, cmdline)
    assert check.verdict == verdict
    assert "no PREEMPT_RT" in check.found and says in check.found
    assert "PREEMPT_RT kernel" in check.fix


def test_governor_performance_passes_others_warn_and_none_skips(tmp_path):
    assert cpu_governor(tmp_path).verdict == Verdict.SKIP
    for cpu in ("cpu0", "cpu1"):
        put(tmp_path, f"devices/system/cpu/{cpu}/cpufreq/scaling_governor", "performance")
    assert cpu_governor(tmp_path).verdict == Verdict.OK
    put(tmp_path, "devices/system/cpu/cpu1/cpufreq/scaling_governor", "powersave")
    check = cpu_governor(tmp_path)
    assert check.verdict == Verdict.WARN and "cpu1 powersave" in check.found and "cpu0" not in check.found
    assert "performance" in check.fix


def test_fifo_rights_by_capability_or_rtprio_limit():
    assert fifo_rights(50, 0, 0, ALL_CAPS).verdict == Verdict.OK
    assert fifo_rights(50, 1000, 0, SYS_NICE_ONLY).verdict == Verdict.OK
    assert fifo_rights(50, 1000, 50, NO_CAPS).verdict == Verdict.OK
    refused = fifo_rights(50, 1000, 10, NO_CAPS)
    assert refused.verdict == Verdict.FAIL
    assert "rtprio limit 10 < 50" in refused.found and "limits.conf" in refused.fix
    assert fifo_rights(50, 0, 0, NO_CAPS).verdict == Verdict.FAIL  # root whose CAP_SYS_NICE was dropped


def test_memlock_rights_by_capability_unlimited_or_a_limit_above_the_address_space():
    assert memlock_rights(0, 8 << 20, ALL_CAPS).verdict == Verdict.OK  # CAP_IPC_LOCK
    assert memlock_rights(1000, INF, NO_CAPS).verdict == Verdict.OK
    short = memlock_rights(1000, 8 << 20, NO_CAPS)  # 8 MiB < 200 MiB mapped
    assert short.verdict == Verdict.FAIL and "8192 KiB" in short.found and "204800 kB" in short.found
    assert "memlock unlimited" in short.fix
    assert memlock_rights(1000, 400 << 20, NO_CAPS).verdict == Verdict.WARN  # enough today, not for a run


def test_isolated_cores(tmp_path):
    assert isolated_cores(tmp_path).verdict == Verdict.SKIP
    put(tmp_path, "devices/system/cpu/isolated", "")
    put(tmp_path, "devices/system/cpu/online", "0-3")
    none = isolated_cores(tmp_path)
    assert none.verdict == Verdict.WARN and "0-3" in none.found and "isolcpus" in none.fix
    put(tmp_path, "devices/system/cpu/isolated", "2-3")
    put(tmp_path, "devices/system/cpu/nohz_full", "2-3")
    some = isolated_cores(tmp_path)
    assert some.verdict == Verdict.OK and "--cpu 2" in some.found and "tickless 2-3" in some.found


def test_socketcan_fails_only_for_a_socketcan_bus(tmp_path):
    assert socketcan(tmp_path, False, None).verdict == Verdict.WARN
    missing = socketcan(tmp_path, False, "can0")
    assert missing.verdict == Verdict.FAIL and "no SocketCAN" in missing.found
    put(tmp_path, "class/net/eth0/type", "1")
    put(tmp_path, "class/net/can0/type", "280")
    put(tmp_path, "class/net/can0/operstate", "down")
    assert "can1" in socketcan(tmp_path, True, "can1").found  # not there: named
    assert socketcan(tmp_path, True, "can1").verdict == Verdict.FAIL
    down = socketcan(tmp_path, True, "can0")
    assert down.verdict == Verdict.FAIL and "ip link set can0 up" in down.fix
    put(tmp_path, "class/net/can0/operstate", "up")
    up = socketcan(tmp_path, True, "can0")
    assert up.verdict == Verdict.OK and "can0 up" in up.found and "eth0" not in up.found


def test_latency_timer_of_each_usb_serial_adapter(tmp_path):
    (skip,) = latency_timers(tmp_path, None)
    assert skip.verdict == Verdict.SKIP
    put(tmp_path, "bus/usb-serial/devices/ttyUSB0/latency_timer", "16")
    put(tmp_path, "bus/usb-serial/devices/ttyUSB1/latency_timer", "1")
    used, fast = latency_timers(tmp_path, "ttyUSB0")
    assert used.verdict == Verdict.FAIL and "16 ms" in used.found and "ttyUSB0/latency_timer" in used.fix
    assert fast.verdict == Verdict.OK
    other, _ = latency_timers(tmp_path, "ttyUSB1")
    assert other.verdict == Verdict.WARN  # slow, but not the config's bus


def test_serial_device_names_the_tty_behind_a_path(tmp_path):
    link = tmp_path / "usb-FTDI_if00"
    link.symlink_to("/dev/ttyUSB3")
    assert serial_device(str(link)) == "ttyUSB3"
    assert serial_device("/dev/ttyACM0@115200") == "ttyACM0"
    assert serial_device("socket://127.0.0.1:5000") is None


def test_ready_means_no_failure():
    ok, warn, skip = (Check("x", v, "") for v in (Verdict.OK, Verdict.WARN, Verdict.SKIP))
    assert ready([ok, warn, skip])
    assert not ready([ok, Check("y", Verdict.FAIL, "broken", "mend it")])
    assert Check("y", Verdict.FAIL, "broken", "mend it").line() == "FAIL y: broken; fix: mend it"
