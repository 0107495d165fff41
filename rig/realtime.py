"""Real-time mode for the 1 kHz loop: SCHED_FIFO (`--realtime PRIO`), locked memory, a pinned CPU (`--cpu N`).

With the default scheduler a woken process can wait milliseconds behind other busy ones, longer than a
1 ms cycle (docs/simulator.md, hardware in the loop). Like ros2_control's controller manager, the loop
runs SCHED_FIFO with its memory locked (a page fault mid-cycle costs what a cycle has) and, if asked, on
one CPU. Every right is checked before anything is opened or moved: a missing one is one line saying
which and how to grant it. What was asked and what was granted is a `RealtimeRecord` (meta.yaml, metrics).

Memory: `lock_memory` is called once the loop's buffers exist (the run's record mapped), right before
activation: it pre-faults the stack, then mlockall(MCL_CURRENT | MCL_FUTURE), so what the loop allocates
later is locked and faulted in when allocated, not when first touched. The run's record (samples.bin, a
shared mapping sized for the whole run: ~0.5 KB a cycle, ~1.7 GB an hour at 1 kHz) is given back with
munlock (`exclude`): locked it would pin the whole run in RAM. Its pages are already populated (the
writer maps it MAP_POPULATE); unlocked, the kernel writes them back as it likes.
"""

from __future__ import annotations

import ctypes
import os
import platform
import resource
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

from rig.errors import RigError

PRIORITY_MIN, PRIORITY_MAX = 1, 99  # SCHED_FIFO's range on Linux
CAP_IPC_LOCK, CAP_SYS_NICE = 14, 23  # linux/capability.h
# mlockall's flags: asm-generic values, and the few architectures that number them otherwise
_MCL = {"ppc": (0x2000, 0x4000), "sparc": (0x2000, 0x4000), "alpha": (0x2000, 0x4000)}
STACK_DEPTH = 400  # Python calls through C deep: ~150 KiB of C stack faulted in here (measured), far
# deeper than the loop's calls go, so its stack never grows into a new page mid-cycle

FIFO_GRANT = ("add `@realtime - rtprio 99` to /etc/security/limits.conf and the user to group realtime "
               "(log in again), or `sudo setcap cap_sys_nice+ep` on the interpreter, or run as root")
LOCK_GRANT = ("add `@realtime - memlock unlimited` to /etc/security/limits.conf (log in again), or "
               "`sudo setcap cap_ipc_lock+ep` on the interpreter, or run as root")


@dataclass(frozen=True)
class RealtimeRequest:
    priority: int | None = None  # SCHED_FIFO at this priority; None: the default scheduler
    cpu: int | None = None  # run on this CPU only
    lock_memory: bool | None = None  # None: with SCHED_FIFO (what --realtime means), else not

    @property
    def lock(self) -> bool:
        return self.priority is not None if self.lock_memory is None else self.lock_memory

    @property
    def any(self) -> bool:
        return self.priority is not None or self.cpu is not None or self.lock


@dataclass
class RealtimeRecord:
    """What was asked for and what the kernel granted, for meta.yaml and metrics.json."""

    asked_priority: int | None
    asked_cpu: int | None
    asked_lock: bool
    policy: str = "SCHED_OTHER"
    priority: int = 0
    cpus: list[int] = field(default_factory=list)
    locked: bool = False
    locked_kib: int | None = None  # VmLck after locking
    unlocked: list[str] = field(default_factory=list)  # buffers given back with munlock, and their size
    refused: str | None = None  # why the lock before activation failed (the run stopped, nothing moved)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    def line(self) -> str:
        sched = f"{self.policy} priority {self.priority}" if self.policy == "SCHED_FIFO" else self.policy
        cpus = ",".join(map(str, self.cpus)) or "?"
        if self.locked:
            memory = f"memory locked ({self.locked_kib} KiB)"
        else:
            memory = "memory to be locked before activation" if self.asked_lock else "memory not locked"
        return f"scheduling: {sched}, CPUs {cpus}, {memory}"


def _status() -> str:
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            return f.read()
    except OSError:
        return ""


def _status_kib(status: str, key: str) -> int | None:
    for line in status.splitlines():
        if line.startswith(f"{key}:"):
            value = line.split(":", 1)[1].split()
            return int(value[0]) if value and value[0].isdigit() else None
    return None


def _caps(status: str) -> int:
    for line in status.splitlines():
        if line.startswith("CapEff:"):
            return int(line.split(":", 1)[1].strip(), 16)
    return 0


def refusal(request: RealtimeRequest, *, caps: int, rtprio: int, memlock: int, vm_kib: int | None,
            cpus_allowed: set[int], fifo_top: int = PRIORITY_MAX) -> str | None:
    """The one line naming the first right `request` lacks and how to grant it; None when all are there.
    A function of the rights alone (effective capabilities, rlimits, the address space, the CPUs)."""
    prio, cpu = request.priority, request.cpu
    if prio is not None:
        if not PRIORITY_MIN <= prio <= fifo_top:
            return f"--realtime: priority {prio} is outside SCHED_FIFO's {PRIORITY_MIN}..{fifo_top}"
        if not caps >> CAP_SYS_NICE & 1 and rtprio < prio:
            return (f"--realtime {prio}: not permitted to use SCHED_FIFO (no CAP_SYS_NICE, rtprio limit "
                    f"{rtprio}); {FIFO_GRANT}")
    if request.lock and not caps >> CAP_IPC_LOCK & 1 and memlock != resource.RLIM_INFINITY:
        if vm_kib is None or memlock < vm_kib * 1024:
            mapped = f"{vm_kib} KiB" if vm_kib is not None else "its address space"
            return (f"--realtime: not permitted to lock memory (no CAP_IPC_LOCK, memlock limit "
                    f"{memlock >> 10} KiB < this process's {mapped} mapped); {LOCK_GRANT}")
    if cpu is not None and cpu not in cpus_allowed:
        shown = ",".join(map(str, sorted(cpus_allowed)))
        return f"--cpu {cpu}: not a CPU this process may run on (allowed: {shown})"
    return None


def check_rights(request: RealtimeRequest) -> None:
    """Raise RigError (one line) if this process lacks a right `request` needs. Before anything moves."""
    if request.priority is not None and not hasattr(os, "sched_setscheduler"):
        raise RigError("--realtime: this platform has no SCHED_FIFO (os.sched_setscheduler is Linux only)")
    if request.cpu is not None and not hasattr(os, "sched_setaffinity"):
        raise RigError("--cpu: this platform cannot pin a process (os.sched_setaffinity is Linux only)")
    status = _status()
    why = refusal(
        request, caps=_caps(status), rtprio=resource.getrlimit(resource.RLIMIT_RTPRIO)[0],
        memlock=resource.getrlimit(resource.RLIMIT_MEMLOCK)[0], vm_kib=_status_kib(status, "VmSize"),
        cpus_allowed=os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else set(),
        fifo_top=os.sched_get_priority_max(os.SCHED_FIFO) if hasattr(os, "SCHED_FIFO") else PRIORITY_MAX)
    if why is not None:
        raise RigError(why)


def enter_realtime(request: RealtimeRequest) -> RealtimeRecord:
    """Check every right, then pin the process and make it SCHED_FIFO. Threads started later inherit
    both; memory is locked later, by lock_memory, once the loop's buffers exist."""
    check_rights(request)
    record = RealtimeRecord(request.priority, request.cpu, request.lock)
    try:
        if request.cpu is not None:
            os.sched_setaffinity(0, {request.cpu})
        if request.priority is not None:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(request.priority))
    except PermissionError:  # a right the check could not see (a cgroup, a seccomp policy)
        raise RigError(f"--realtime {request.priority}: not permitted to use SCHED_FIFO; {FIFO_GRANT}") \
            from None
    except OSError as exc:
        raise RigError(f"--realtime/--cpu refused by the kernel: {exc.strerror or exc}") from None
    return granted(record)


def granted(record: RealtimeRecord) -> RealtimeRecord:
    """The record with what the kernel reports for this thread now."""
    if hasattr(os, "sched_getscheduler"):
        policy = os.sched_getscheduler(0)
        record.policy = "SCHED_FIFO" if policy == os.SCHED_FIFO else (
            "SCHED_RR" if policy == os.SCHED_RR else "SCHED_OTHER")
        record.priority = os.sched_getparam(0).sched_priority
    if hasattr(os, "sched_getaffinity"):
        record.cpus = sorted(os.sched_getaffinity(0))
    return record


def _deep(n: int) -> int:
    return 0 if n <= 0 else len(list(map(_deep, (n - 1,))))  # through map: each level a C frame too


def prefault_stack(depth: int = STACK_DEPTH) -> None:
    """Grow this thread's C stack to what `depth` nested calls take, so locking covers it."""
    _deep(depth)


def _libc() -> ctypes.CDLL:
    return ctypes.CDLL(None, use_errno=True)


def lock_memory(record: RealtimeRecord, exclude: Sequence[tuple[str, Any]] = ()) -> RealtimeRecord:
    """Pre-fault the stack, mlockall(MCL_CURRENT | MCL_FUTURE), then munlock each (name, writable buffer)
    of `exclude` (the run's record). Raises RigError naming the right if the kernel refuses."""
    prefault_stack()
    current, future = _MCL.get(platform.machine().rstrip("0123456789le_"), (1, 2))
    libc = _libc()
    if libc.mlockall(current | future) != 0:
        err = ctypes.get_errno()
        limit = resource.getrlimit(resource.RLIMIT_MEMLOCK)[0]
        shown = "unlimited" if limit == resource.RLIM_INFINITY else f"{limit >> 10} KiB"
        mapped = _status_kib(_status(), "VmSize")
        raise RigError(f"--realtime: mlockall refused ({os.strerror(err)}; memlock limit {shown}, this "
                       f"process maps {mapped} KiB); {LOCK_GRANT}")
    for name, buffer in exclude:
        view = (ctypes.c_char * len(buffer)).from_buffer(buffer)
        try:
            if libc.munlock(ctypes.c_void_p(ctypes.addressof(view)), ctypes.c_size_t(len(buffer))) != 0:
                raise RigError(f"munlock of {name} failed: {os.strerror(ctypes.get_errno())}")
        finally:
            del view  # the buffer's export ends here: it may be closed or resized again
        record.unlocked.append(f"{name} {len(buffer) >> 10} KiB")
    record.locked = True
    record.locked_kib = _status_kib(_status(), "VmLck")
    return record


def unlock_memory() -> None:
    """munlockall: for a process that goes on after its loop (tests, a campaign worker)."""
    _libc().munlockall()
