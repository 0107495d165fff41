"""`rig doctor`: is this host ready to run the 1 kHz loop? One verdict a check, and the fix.

The host's checks (rig.doctor.host), the configured bus (rig.doctor.bus), then the timing probe
(rig.doctor.probe). `diagnose` runs them all; each check is a function of what it reads, for the tests.
"""

from __future__ import annotations

import os
import resource
from collections.abc import Iterator
from pathlib import Path

from rig.config import RigConfig
from rig.errors import RigError

from .checks import Check, Verdict, ready

__all__ = ["Check", "Verdict", "diagnose", "host_checks", "bus_checks", "ready"]


def _text(path: Path) -> str:
    try:
        return path.read_text(encoding="ascii", errors="replace")
    except OSError:
        return ""


def configured_serial(cfg: RigConfig) -> str | None:
    """The device path the config's bus opens as a serial line (serial framing or SLCAN), if any."""
    bus = cfg.bus
    if bus.kind == "serial":
        return bus.serial.url
    if bus.can.interface in ("slcan", "uarm-slcan"):
        return bus.can.channel
    return None


def fifo_permitted(priority: int, status_text: str) -> bool:
    from .host import fifo_rights

    rights = fifo_rights(priority, os.geteuid(), resource.getrlimit(resource.RLIMIT_RTPRIO)[0], status_text)
    return rights.verdict == Verdict.OK


def host_checks(cfg: RigConfig, priority: int, *, sys_root: Path = Path("/sys"),
                proc_self: Path = Path("/proc/self")) -> list[Check]:
    from . import host

    status = _text(proc_self / "status")
    cmdline = _text(Path("/proc/cmdline"))
    can_bus = cfg.bus.can
    on_socketcan = cfg.bus.kind == "can" and can_bus.interface == "socketcan"
    socketcan_channel = can_bus.channel if on_socketcan else None
    return [
        host.kernel_preemption(sys_root, os.uname().version, cmdline),
        host.cpu_governor(sys_root),
        host.fifo_rights(priority, os.geteuid(), resource.getrlimit(resource.RLIMIT_RTPRIO)[0], status),
        host.memlock_rights(os.geteuid(), resource.getrlimit(resource.RLIMIT_MEMLOCK)[0], status),
        host.isolated_cores(sys_root),
        host.socketcan(sys_root, host.af_can_available(), socketcan_channel),
        *host.latency_timers(sys_root, host.serial_device(configured_serial(cfg))),
    ]


def bus_checks(cfg: RigConfig, backend: str) -> list[Check]:
    """Open the configured bus (or, backend sim, the in-process simulated rig) and check its nodes."""
    from rig.experiment.backend import open_backend

    from .bus import check_bus

    if backend == "rig" and cfg.bus.kind == "can" and cfg.bus.can.interface == "virtual":
        return [Check("bus", Verdict.FAIL, f"bus.can.interface virtual (channel {cfg.bus.can.channel}) "
                      "reaches only this process: no rig can answer on it",
                      "set bus.can.interface to the adapter's python-can interface (socketcan, slcan, pcan, "
                      "...) or bus.kind serial; or check the simulated rig with --backend sim")]
    try:
        with open_backend(cfg, backend) as b:
            opened = Check("bus", Verdict.OK, f"{b.transport.name} opened")
            return [opened, *check_bus(b.transport, b.cfg)]
    except RigError as exc:
        return [Check("bus", Verdict.FAIL, str(exc), "check the config's bus keys and that the adapter is "
                      "plugged in and not held by another process")]


def diagnose(cfg: RigConfig, backend: str, *, priority: int = 50, probe_s: float = 2.0,
             sys_root: Path = Path("/sys")) -> Iterator[Check]:
    """Every check in order, yielded as it is done (the command prints each line as it comes)."""
    from .probe import probe

    yield from host_checks(cfg, priority, sys_root=sys_root)
    yield from bus_checks(cfg, backend)
    status = _text(Path("/proc/self/status"))
    yield from probe(cfg.timing, probe_s, priority, fifo_permitted(priority, status))
