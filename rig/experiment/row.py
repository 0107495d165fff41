"""One row of the run's record per control cycle: named fields, from which the columns are generated.

Each field of `Row` is a float or a tuple of floats; `FIELDS` says how a field spreads over columns
(one column, one per joint, the two of λ, the six wrench axes) and its SI unit. The record's header,
samples.csv's header and the readers all come from here, so no list of columns is matched by position.
"""

from __future__ import annotations

from typing import NamedTuple

from rig.runlog.record import Column
from rig.sensor.equations import WRENCH_AXES, WRENCH_UNITS

NAN = float("nan")

Vec = tuple[float, ...]


class Row(NamedTuple):
    cycle: float
    t: float
    q: Vec  # measured (encoder)
    dq: Vec  # estimated
    qd: Vec  # reference
    dqd: Vec
    x1: float  # eq. (7)
    x2: float
    tau: Vec  # commanded (after the supervisor's clamp)
    tau_d: Vec  # disturbance (simulation only, else NaN)
    q_true: Vec  # the plant's true state (simulation only, else NaN)
    dq_true: Vec
    lam: Vec  # λ of eq. (4): the multipliers of φ the controller maps [Fx, Mz] to (rig.model.contact)
    lam_c: Vec
    lam_true: Vec  # the plant's true multipliers (simulation only)
    wrench: Vec  # the sensor's wrench
    wrench_true: Vec  # the true wrench at the sensor (simulation only)
    wrench_valid: float
    theta_norm: float
    drive_enabled: Vec  # per joint, 0/1 from the drives' status bits
    drive_brake: Vec
    drive_fault: Vec
    drive_watchdog: Vec
    heartbeat_age: Vec  # s since each drive's last heartbeat
    heartbeat_age_daq: float
    bus_errors: float  # frames the transport dropped (error frames, CRC/framing), running total
    missing: float  # state frames missing this cycle
    stale: float  # state frames of another cycle received this cycle
    phase: float  # 0 the experiment, 1 the approach to its start, 2 the hold there (rig.experiment.approach)
    overrun: float  # 1 when the wall-clock cycle began late
    late_us: float  # how late the cycle began (wall clock; 0 in lockstep)
    compute_us: float  # host CPU after the state is in: estimation + supervisor + control + encode


# field -> (how it spreads over columns, unit); kinds: "1" one column, "n" per joint, "2" λ's two, "6" axes
FIELDS: dict[str, tuple[str, str]] = {
    "cycle": ("1", ""), "t": ("1", "s"),
    "q": ("n", "rad"), "dq": ("n", "rad/s"), "qd": ("n", "rad"), "dqd": ("n", "rad/s"),
    "x1": ("1", "rad"), "x2": ("1", "rad/s"),
    "tau": ("n", "N·m"), "tau_d": ("n", "N·m"), "q_true": ("n", "rad"), "dq_true": ("n", "rad/s"),
    "lam": ("2", "N|N·m"), "lam_c": ("2", "N|N·m"), "lam_true": ("2", "N|N·m"),
    "wrench": ("6", ""), "wrench_true": ("6", ""), "wrench_valid": ("1", ""), "theta_norm": ("1", ""),
    "drive_enabled": ("n", ""), "drive_brake": ("n", ""), "drive_fault": ("n", ""),
    "drive_watchdog": ("n", ""), "heartbeat_age": ("n", "s"), "heartbeat_age_daq": ("1", "s"),
    "bus_errors": ("1", ""), "missing": ("1", ""), "stale": ("1", ""), "phase": ("1", ""),
    "overrun": ("1", ""),
    "late_us": ("1", "µs"), "compute_us": ("1", "µs"),
}
# Column names kept from the first samples.csv layout, which the lab's scripts read.
_PREFIX = {"lam": "lambda", "lam_c": "lambda_c", "lam_true": "lambda_true"}
assert tuple(FIELDS) == Row._fields, "FIELDS and Row must list the same fields in the same order"
# What the runner knows only after the cycle's write: the row's last columns, set in the flat values.
LOOP_FIELDS = ("overrun", "late_us", "compute_us")
assert Row._fields[-len(LOOP_FIELDS):] == LOOP_FIELDS and all(FIELDS[f][0] == "1" for f in LOOP_FIELDS)


def loop_slice(n: int) -> slice:
    """Where LOOP_FIELDS sit in the flat row (its end): the runner writes them after the cycle's write."""
    at = layout(n)
    return slice(at[LOOP_FIELDS[0]].start, at[LOOP_FIELDS[-1]].stop)


def width(name: str, n: int) -> int:
    """How many columns field `name` takes for an arm of n joints."""
    return {"1": 1, "n": n, "2": 2, "6": 6}[FIELDS[name][0]]


def layout(n: int) -> dict[str, slice]:
    """Where each field's numbers sit in the flat row (values(), the record's columns), for n joints."""
    out: dict[str, slice] = {}
    at = 0
    for name in FIELDS:
        out[name] = slice(at, at + width(name, n))
        at += width(name, n)
    return out


def from_values(flat: list[float], n: int) -> Row:
    """The Row whose values() are `flat` (one float per column): the inverse of values()."""
    return Row(**{name: flat[s.start] if FIELDS[name][0] == "1" else tuple(flat[s])
                  for name, s in layout(n).items()})


def columns(n: int) -> tuple[Column, ...]:
    """The record's columns for an arm of n joints, in Row order."""
    out: list[Column] = []
    for name, (kind, unit) in FIELDS.items():
        prefix = _PREFIX.get(name, name)
        if kind == "1":
            out.append(Column(name, unit))
        elif kind == "n":
            out += [Column(f"{prefix}{i}", unit) for i in range(1, n + 1)]
        elif kind == "2":
            out += [Column(f"{prefix}{i}", u) for i, u in enumerate(unit.split("|"), start=1)]
        else:
            suffix = name[len("wrench"):]  # "" or "_true"
            out += [Column(f"{axis}{suffix}", u) for axis, u in zip(WRENCH_AXES, WRENCH_UNITS, strict=True)]
    return tuple(out)


def values(row: Row) -> list[float]:
    """The row's numbers in column order; the reference for Cycle.values, which fills the same flat row
    in place without building a Row."""
    out: list[float] = []
    add, extend = out.append, out.extend
    for v in row:
        if type(v) is tuple:
            extend(v)
        else:
            add(v)
    return out
