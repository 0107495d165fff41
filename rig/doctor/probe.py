"""The timing probe: the loop's own clock (rig.clock.WallClock) paced at the configured rate with nothing
else to do, its cycle-start lateness measured, with and without SCHED_FIFO.

The verdict against the cycle's budget, from issue 22's goals: overruns (a cycle starting past its frame
window, deadline_fraction of the period) at most 0.1 % of cycles, else FAIL; lateness p99 at most 10 %
of the period (100 µs at 1 kHz), else WARN: the frames then get less of their window.
"""

from __future__ import annotations

import math
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from rig.clock import WallClock
from rig.config.bus import TimingConfig

from .checks import Check, Verdict

OVERRUN_SHARE_MAX = 0.001
LATE_P99_SHARE_MAX = 0.10


@dataclass(frozen=True)
class Lateness:
    mode: str  # "default scheduling", "SCHED_FIFO 50"
    cycles: int
    p50_us: float
    p99_us: float
    max_us: float
    overruns: int


def percentile(sorted_values: list[float], q: float) -> float:
    """The nearest-rank q-quantile (0 < q <= 1) of sorted values: the smallest value with at least q of
    them at or below it."""
    n = len(sorted_values)
    return sorted_values[min(n - 1, max(0, math.ceil(q * n) - 1))]


def measure(timing: TimingConfig, seconds: float, mode: str, *, now: Callable[[], float] = time.monotonic,
            sleep: Callable[[float], None] = time.sleep) -> Lateness:
    """Pace `seconds` worth of cycles on a WallClock and collect each cycle's lateness."""
    clock = WallClock(timing, now=now, sleep=sleep)
    cycles = max(1, round(seconds * timing.rate_hz))
    late = [0.0] * cycles  # allocated before the clock starts: the probe's loop appends nothing
    clock.start()
    for k in range(cycles):
        clock.begin(k)
        late[k] = clock.late
    late.sort()
    return Lateness(mode, cycles, percentile(late, 0.5) * 1e6, percentile(late, 0.99) * 1e6,
                    late[-1] * 1e6, clock.overruns)


def verdict(result: Lateness, timing: TimingConfig) -> Check:
    period_us = timing.period * 1e6
    found = (f"{result.cycles} cycles at {timing.rate_hz:g} Hz, start late p50 {result.p50_us:.0f} µs, "
             f"p99 {result.p99_us:.0f} µs, max {result.max_us:.0f} µs, overruns {result.overruns}")
    name = f"timing probe, {result.mode}"
    fifo = result.mode.startswith("SCHED_FIFO")
    fix = ("the kernel delays even a SCHED_FIFO thread: see the kernel check (PREEMPT_RT); isolate a core "
           "and pin the loop with --cpu" if fifo else
           "run with --realtime (and --cpu on an isolated core); see the kernel and CPU checks")
    if result.overruns > OVERRUN_SHARE_MAX * result.cycles:
        return Check(name, Verdict.FAIL, f"{found} (> {OVERRUN_SHARE_MAX:.1%} of cycles)", fix)
    if result.p99_us > LATE_P99_SHARE_MAX * period_us:
        return Check(name, Verdict.WARN, f"{found}: p99 above {LATE_P99_SHARE_MAX:.0%} of the "
                     f"{period_us:.0f} µs period eats into the frames' window",
                     fix if fifo else "run with --realtime; a PREEMPT_RT kernel brings p99 to tens of µs")
    return Check(name, Verdict.OK, found)


def measure_fifo(timing: TimingConfig, seconds: float, priority: int) -> Lateness:
    """The same probe in a thread of its own at SCHED_FIFO `priority` (Linux schedules threads one by one:
    the doctor's own thread keeps its policy). Raises OSError if refused."""
    out: list[Lateness | BaseException] = []

    def body() -> None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            out.append(measure(timing, seconds, f"SCHED_FIFO {priority}"))
        except BaseException as exc:  # handed to the caller's thread
            out.append(exc)

    thread = threading.Thread(target=body, name="rig-doctor-probe", daemon=True)
    thread.start()
    thread.join(seconds + 10.0)  # a probe that does not end within that has not measured anything sane
    if not out:
        raise OSError("the SCHED_FIFO probe did not finish")
    if isinstance(out[0], BaseException):
        raise out[0]
    return out[0]


def probe(timing: TimingConfig, seconds: float, priority: int, fifo_permitted: bool) -> list[Check]:
    """`seconds` in all: half at default scheduling, half at SCHED_FIFO when permitted (else all default)."""
    if not fifo_permitted or not hasattr(os, "sched_setscheduler"):
        checks = [verdict(measure(timing, seconds, "default scheduling"), timing)]
        return checks + [Check(f"timing probe, SCHED_FIFO {priority}", Verdict.SKIP,
                               "SCHED_FIFO not permitted (see above)")]
    checks = [verdict(measure(timing, seconds / 2, "default scheduling"), timing)]
    try:
        checks.append(verdict(measure_fifo(timing, seconds / 2, priority), timing))
    except OSError as exc:
        checks.append(Check(f"timing probe, SCHED_FIFO {priority}", Verdict.FAIL,
                            f"refused: {exc.strerror or exc}", "see the SCHED_FIFO check"))
    return checks
