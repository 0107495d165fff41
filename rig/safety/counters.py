"""What the supervisor's checks carry from one cycle to the next: one slotted object, public by name.

The Python checks (rig.safety.supervisor) and the compiled screen (rig/csrc/safety.c) read and write the
same object: the C finds each field by the name declared here (at construction; a name missing from
__slots__ is an error then, not a silent miss), so a rename here is a rename for both.
"""

from __future__ import annotations

from collections import deque


class Counters:
    __slots__ = ("operator", "missing", "started", "overruns_seen", "late", "late_cycles", "not_finite",
                 "codes", "same", "clamps", "tau", "seen", "seen_q", "seen_w")

    def __init__(self, n: int) -> None:
        self.operator: str | None = None  # the operator's e-stop source, once asked for
        self.missing: dict[str, int] = {}  # frame name -> consecutive cycles missing or stale
        self.started = False  # the first complete cycle has come
        self.overruns_seen = 0  # the clock's overrun count at the last check
        self.late = 0  # consecutive late cycles
        self.late_cycles: deque[int] = deque()  # the cycles that began late among the last N (at most M)
        self.not_finite = 0  # consecutive cycles with a non-finite q, dq or wrench (once started)
        self.codes: list[int] = []  # each DAQ channel's last fresh code ...
        self.same = [0] * 6  # ... and how many fresh cycles running it has read it
        self.clamps = [0] * n  # commands clamped, per joint, since construction
        self.tau: tuple[float, ...] = (0.0,) * n  # the command after the last check: clamped, or zero
        self.seen: object = None  # the last state checked, and its q and wrench as floats
        self.seen_q: list[float] = []
        self.seen_w: list[float] = []
