"""The host's checks: kernel, CPU clocks, real-time rights, isolated cores, SocketCAN, USB-serial timers.

Each check is a function of what it reads (a sysfs root, a /proc/self/status text, the uname string), so a
test feeds it a fake tree; `rig doctor` passes the real ones.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from rig.realtime import CAP_IPC_LOCK, CAP_SYS_NICE, FIFO_GRANT, LOCK_GRANT

from .checks import Check, Verdict

ARPHRD_CAN = "280"  # /sys/class/net/*/type of a CAN interface (linux/if_arp.h)
_RT_FIX = ("boot a PREEMPT_RT kernel (in mainline since Linux 6.12, CONFIG_PREEMPT_RT=y; Ubuntu: "
           "`pro enable realtime-kernel`; Debian: linux-image-rt-amd64)")


def _read(path: Path) -> str | None:
    try:
        return path.read_text(encoding="ascii", errors="replace").strip()
    except OSError:
        return None


def _dynamic_mode(sys_root: Path, cmdline: str) -> str | None:
    """The preemption model a PREEMPT_DYNAMIC kernel runs: debugfs marks it "(full)"; else preempt=."""
    text = _read(sys_root / "kernel/debug/sched/preempt")
    if text:
        found = re.search(r"\((\w+)\)", text)
        if found:
            return found.group(1)
    found = re.search(r"(?:^|\s)preempt=(\w+)", cmdline)
    return found.group(1) if found else None


def kernel_preemption(sys_root: Path, uname_version: str, cmdline: str) -> Check:
    """PREEMPT_RT (/sys/kernel/realtime, the uname string), else which preemption model runs."""
    name = "kernel preemption"
    if _read(sys_root / "kernel/realtime") == "1" or "PREEMPT_RT" in uname_version.split():
        return Check(name, Verdict.OK, f"PREEMPT_RT ({uname_version})")
    tokens = uname_version.split()
    if "PREEMPT_DYNAMIC" in tokens:
        mode = _dynamic_mode(sys_root, cmdline)
        model = f"PREEMPT_DYNAMIC running {mode or 'an unknown model (no debugfs, no preempt= given)'}"
    elif "PREEMPT" in tokens:
        mode, model = "full", "PREEMPT (full)"
    else:
        mode, model = "voluntary", "no forced preemption (none or voluntary)"
    found = f"no PREEMPT_RT: {model}; a woken loop can wait ms behind the kernel even at SCHED_FIFO"
    if mode in ("none", "voluntary"):
        fix = _RT_FIX + (", or at least boot with preempt=full" if "PREEMPT_DYNAMIC" in tokens else "")
        return Check(name, Verdict.FAIL, found, fix)
    return Check(name, Verdict.WARN, found, _RT_FIX)


def cpu_governor(sys_root: Path) -> Check:
    """Every CPU's cpufreq governor: `performance` keeps the clock up between cycles."""
    name = "CPU frequency governor"
    files = sorted((sys_root / "devices/system/cpu").glob("cpu[0-9]*/cpufreq/scaling_governor"))
    if not files:
        return Check(name, Verdict.SKIP, "no cpufreq in sysfs (a VM, or the clock is set by firmware)")
    govs = {f.parent.parent.name: _read(f) or "?" for f in files}
    slow = {cpu: g for cpu, g in govs.items() if g != "performance"}
    if not slow:
        return Check(name, Verdict.OK, f"performance on {len(govs)} CPUs")
    shown = ", ".join(f"{cpu} {g}" for cpu, g in slow.items())
    return Check(name, Verdict.WARN, f"{shown}: the clock ramps down between cycles and each wake-up pays it",
                 "`sudo cpupower frequency-set -g performance` (or write performance to "
                 "/sys/devices/system/cpu/cpu*/cpufreq/scaling_governor)")


def status_field(status_text: str, key: str) -> str | None:
    """One field of /proc/<pid>/status ("CapEff", "VmSize", ...), its value text."""
    for line in status_text.splitlines():
        if line.startswith(f"{key}:"):
            return line.split(":", 1)[1].strip()
    return None


def _has_cap(status_text: str, cap: int) -> bool:
    eff = status_field(status_text, "CapEff")
    return eff is not None and bool(int(eff, 16) >> cap & 1)


def _limit(value: int) -> str:
    import resource

    return "unlimited" if value == resource.RLIM_INFINITY else str(value)


def fifo_rights(priority: int, euid: int, rtprio_soft: int, status_text: str) -> Check:
    """May this process run SCHED_FIFO at `priority`: CAP_SYS_NICE (root has it) or an rtprio limit."""
    name = f"SCHED_FIFO {priority}"
    who = "root" if euid == 0 else f"uid {euid}"
    if _has_cap(status_text, CAP_SYS_NICE):
        return Check(name, Verdict.OK, f"permitted ({who} with CAP_SYS_NICE)")
    if rtprio_soft >= priority:
        return Check(name, Verdict.OK, f"permitted (rtprio limit {_limit(rtprio_soft)})")
    return Check(name, Verdict.FAIL, f"not permitted: {who} without CAP_SYS_NICE, rtprio limit "
                 f"{_limit(rtprio_soft)} < {priority}", FIFO_GRANT)


def memlock_rights(euid: int, memlock_soft: int, status_text: str) -> Check:
    """May this process lock its memory: mlockall(MCL_CURRENT) needs a memlock limit above the whole address
    space (VmSize, not what is resident) or CAP_IPC_LOCK."""
    import resource

    name = "locked memory"
    who = "root" if euid == 0 else f"uid {euid}"
    if _has_cap(status_text, CAP_IPC_LOCK):
        return Check(name, Verdict.OK, f"permitted ({who} with CAP_IPC_LOCK)")
    if memlock_soft == resource.RLIM_INFINITY:
        return Check(name, Verdict.OK, "permitted (memlock limit unlimited)")
    vm = status_field(status_text, "VmSize") or "? kB"
    vm_bytes = int(vm.split()[0]) * 1024 if vm.split()[0].isdigit() else None
    grant = LOCK_GRANT
    if vm_bytes is not None and memlock_soft >= vm_bytes:
        return Check(name, Verdict.WARN, f"memlock limit {memlock_soft >> 20} MiB covers this process's "
                     f"{vm_bytes >> 20} MiB mapped now, not a run's (which maps more)", grant)
    return Check(name, Verdict.FAIL, f"memlock limit {memlock_soft >> 10} KiB < this process's {vm} mapped, "
                 f"without CAP_IPC_LOCK: mlockall would be refused", grant)


def isolated_cores(sys_root: Path) -> Check:
    """Cores kept free of other work (isolcpus, nohz_full): the loop pinned to one meets no one there."""
    name = "isolated cores"
    cpu = sys_root / "devices/system/cpu"
    isolated = _read(cpu / "isolated")
    if isolated is None:
        return Check(name, Verdict.SKIP, f"{cpu / 'isolated'} is not there (not Linux, or an old kernel)")
    nohz = _read(cpu / "nohz_full") or ""
    if isolated:
        tickless = f", tickless {nohz}" if nohz and nohz != "(null)" else ""
        first = re.split(r"[,-]", isolated)[0]
        return Check(name, Verdict.OK, f"CPUs {isolated} isolated{tickless}: run with --cpu {first}")
    online = _read(cpu / "online") or "?"
    return Check(name, Verdict.WARN, f"none (CPUs {online} all take any work): the loop shares its core",
                 "boot with isolcpus=N nohz_full=N rcu_nocbs=N (a core of your choice) and run with --cpu N")


def socketcan(sys_root: Path, af_can: bool, configured: str | None) -> Check:
    """AF_CAN in the kernel and the CAN interfaces it has; `configured` is the channel a socketcan bus
    names (the check fails for it), None when the config uses another bus (then it only informs)."""
    name = "SocketCAN"
    nets = sorted(p.parent.name for p in (sys_root / "class/net").glob("*/type") if _read(p) == ARPHRD_CAN)
    states = {n: _read(sys_root / "class/net" / n / "operstate") or "?" for n in nets}
    shown = ", ".join(f"{n} {s}" for n, s in states.items())
    bad = Verdict.FAIL if configured else Verdict.WARN
    use = f" (the config's bus is socketcan {configured})" if configured else " (the config uses another bus)"
    if not af_can:
        return Check(name, bad, "no SocketCAN: the kernel refuses AF_CAN sockets" + use,
                     "a kernel with CONFIG_CAN and CONFIG_CAN_RAW (`sudo modprobe can_raw`), or another "
                     "python-can interface (slcan, socketcand, pcan, ...)")
    if configured and configured not in nets:
        return Check(name, Verdict.FAIL, f"no interface {configured} (CAN interfaces: {shown or 'none'})",
                     f"plug the adapter in, or `sudo ip link set {configured} up type can bitrate 1000000`")
    if configured and states.get(configured) not in ("up", "unknown"):
        return Check(name, Verdict.FAIL, f"{configured} is {states[configured]}",
                     f"`sudo ip link set {configured} up type can bitrate 1000000`")
    return Check(name, Verdict.OK, f"AF_CAN available; CAN interfaces: {shown or 'none'}" + use)


def af_can_available() -> bool:
    import socket

    if not hasattr(socket, "AF_CAN"):
        return False
    try:
        socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW).close()
    except OSError:
        return False
    return True


def serial_device(path: str | None) -> str | None:
    """The tty name (ttyUSB0) of a device path, following /dev/serial/by-id links; None for a URL."""
    if not path or "://" in path:
        return None
    path = path.split("@", 1)[0]  # slcan's channel may end in @baud
    return Path(os.path.realpath(path)).name


def latency_timers(sys_root: Path, configured: str | None) -> list[Check]:
    """Each USB-serial adapter's latency timer: how long it holds bytes before sending them to the host
    (an FTDI's default 16 ms ruins a 1 ms cycle). `configured` is the tty the config's bus uses."""
    files = sorted((sys_root / "bus/usb-serial/devices").glob("*/latency_timer"))
    if not files:
        what = f" ({configured} has none: not a USB-serial adapter)" if configured else ""
        return [Check("USB-serial latency timer", Verdict.SKIP, f"no USB-serial adapter in sysfs{what}")]
    out = []
    for f in files:
        tty, value = f.parent.name, _read(f)
        name = f"latency timer {tty}"
        fix = (f"`echo 1 | sudo tee {f}`, or for good a udev rule: ACTION==\"add\", "
               'SUBSYSTEM=="usb-serial", DRIVER=="ftdi_sio", ATTR{latency_timer}="1"')
        if value is None or not value.isdigit():
            out.append(Check(name, Verdict.WARN, f"{f} unreadable", fix))
        elif int(value) <= 1:
            out.append(Check(name, Verdict.OK, f"{value} ms"))
        else:
            used = tty == configured
            out.append(Check(name, Verdict.FAIL if used else Verdict.WARN,
                             f"{value} ms: answers reach the host up to {value} ms late"
                             + (" (the config's bus)" if used else " (not the config's bus)"), fix))
    return out
