"""The dashboard's panels as Rich renderables, drawn from a RunSource (or, for the bus, BusStats).

Pure functions of what the source holds, so the Textual app only places them and the tests can read
them as text. Angles are shown in degrees (named so), everything else in SI. An absent column is "n/a".
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from rich.console import Console, RenderableType
from rich.table import Table
from rich.text import Text

from .busstats import BusStats
from .limits import WRENCH
from .source import RunSource

NA = "n/a"
_BLOCKS = "▁▂▃▄▅▆▇█"
DRIVE_FLAGS = (("drive_enabled", "EN"), ("drive_brake", "BRK"), ("drive_fault", "FLT"),
               ("drive_watchdog", "WDG"))


def _num(v: float | None, fmt: str = "{:+.3f}") -> str:
    return NA if v is None or not math.isfinite(v) else fmt.format(v)


def _deg(v: float | None) -> float | None:
    return None if v is None else math.degrees(v)


def _of(v: float | None, limit: float | None, fmt: str = "{:+.3f}") -> Text:
    """value / limit, red at or past the limit, yellow past 80 % of it."""
    if v is None or not math.isfinite(v):
        return Text(NA)
    text = fmt.format(v) + (" / " + fmt.format(limit).lstrip("+") if limit is not None else "")
    style = ""
    if limit:
        ratio = abs(v) / limit
        style = "bold red" if ratio >= 1 else "yellow" if ratio >= 0.8 else ""
    return Text(text, style=style)


def _buckets(values: np.ndarray, width: int) -> np.ndarray:
    chunks = np.array_split(np.asarray(values, dtype=float), min(width, len(values)))
    return np.array([np.nanmean(c) if np.isfinite(c).any() else np.nan for c in chunks])


def sparkline(values: np.ndarray | None, width: int = 40) -> str:
    """The last `width` buckets of a series as block characters (bucket means; NaN shown as a space),
    scaled from their lowest to their highest mean: sparkline_scale says what that is."""
    if values is None or len(values) == 0:
        return NA
    means = _buckets(values, width)
    finite = means[np.isfinite(means)]
    if finite.size == 0:
        return " " * len(means)
    lo, hi = float(finite.min()), float(finite.max())
    span = hi - lo or 1.0
    return "".join(" " if not math.isfinite(m) else _BLOCKS[min(7, int((m - lo) / span * 8))] for m in means)


def sparkline_scale(values: np.ndarray | None, width: int = 40) -> str:
    """What a sparkline's lowest and highest block stand for: "lo .. hi" of its bucket means."""
    if values is None or len(values) == 0:
        return NA
    means = _buckets(values, width)
    finite = means[np.isfinite(means)]
    if finite.size == 0:
        return NA
    return f"{float(finite.min()):.3g} .. {float(finite.max()):.3g}"


def plain(renderable: RenderableType, width: int = 120) -> str:
    """A renderable as plain text, for the tests and the tmux bench."""
    console = Console(width=width, record=True, file=_Null(), color_system=None)
    console.print(renderable)
    return console.export_text()


class _Null:
    def write(self, s: str) -> int:
        return len(s)

    def flush(self) -> None:
        pass


def joints_panel(src: RunSource) -> Table:
    lim = src.limits
    n = src.n_joints
    table = Table(title="joints", expand=True)
    for col in ("joint", "q_deg", "qd_deg", "dq rad/s", "tau N·m / clamp", "err_deg / limit", "drive"):
        table.add_column(col)
    q, qd, dq, tau = src.joints("q"), src.joints("qd"), src.joints("dq"), src.joints("tau")
    err_limit = _deg(lim.tracking_error)
    for i in range(n):
        name = lim.joint_names[i] if i < len(lim.joint_names) else f"joint{i + 1}"
        qi = q[i] if q else None
        qdi = qd[i] if qd else None
        err = _deg(qi - qdi) if qi is not None and qdi is not None else None
        clamp = lim.torque_clamp[i] if lim.torque_clamp and i < len(lim.torque_clamp) else None
        flags = []
        for prefix, short in DRIVE_FLAGS:
            v = src.value(f"{prefix}{i + 1}")
            if v is None:
                flags.append(f"{short} {NA}")
            elif v:
                flags.append(short)
        drive = " ".join(flags) if flags else "off"
        table.add_row(name, _num(_deg(qi)), _num(_deg(qdi)), _num(dq[i] if dq else None),
                      _of(tau[i] if tau else None, clamp), _of(err, err_limit), drive)
    return table


def wrench_panel(src: RunSource) -> Table:
    lim = src.limits
    table = Table(title="wrench (N, N·m) and λ", expand=True)
    for col in ("axis", "value", "trip", "range", "flag"):
        table.add_column(col)
    for k, axis in enumerate(WRENCH):
        v = src.value(axis)
        trip = lim.wrench_trip[k] if lim.wrench_trip else None
        top = lim.wrench_range[k] if lim.wrench_range else None
        flag = ""
        if v is not None and math.isfinite(v):
            if top is not None and abs(v) >= top:
                flag = "SATURATED"
            elif trip is not None and abs(v) >= trip:
                flag = "OVER TRIP"
        table.add_row(axis, _of(v, trip), _num(trip, "{:.4g}"), _num(top, "{:.4g}"), Text(flag, "bold red"))
    lam_d = lim.lambda_d or (None, None)
    for k in (1, 2):
        v = src.value(f"lambda{k}")
        table.add_row(f"λ{k}", _of(v, lim.constraint_trip[k - 1] if lim.constraint_trip else None),
                      f"λd {_num(lam_d[k - 1])}", "", "")
    valid = src.value("wrench_valid")
    table.caption = "wrench valid" if valid else (f"wrench valid {NA}" if valid is None else "wrench INVALID")
    return table


def nodes_panel(src: RunSource) -> Table:
    table = Table(title="nodes and bus", expand=True)
    for col in ("node", "kind", "state", "hb age s", "frames/s", "missing", "stale", "faults"):
        table.add_column(col)
    bus = src.bus
    joints = src.limits.joint_nodes
    for node in sorted(bus.nodes):
        st = bus.nodes[node]
        # The loop's own view of the heartbeat (record column) when it has one; else the trace's.
        col = ("heartbeat_age_daq" if node == src.limits.daq_node else
               f"heartbeat_age{joints.index(node) + 1}" if node in joints else None)
        age = src.value(col) if col else None
        if age is None:
            age = st.heartbeat_age(bus.now)
        timeout = src.limits.heartbeat_timeout
        table.add_row(str(node), st.kind, st.state or NA, _of(age, timeout, "{:.3f}"),
                      f"{st.rate(bus.now, bus.window):.0f}", str(st.missing), str(st.stale),
                      ",".join(st.faults[-3:]) or "-")
    load = bus.load()
    errs = src.value("bus_errors")
    table.caption = (f"bus {bus.rate():.0f} frames/s, load {_pct(load)} %, "
                     f"error frames {bus.error_frames}, bus_errors {_num(errs, '{:.0f}')}, "
                     f"unknown {bus.unknown}; loop missing {_total(src, 'missing')}, "
                     f"stale {_total(src, 'stale')}")
    return table


def _pct(load: float | None) -> str:
    return _num(None if load is None else 100 * load, "{:.1f}")


def _total(src: RunSource, name: str) -> str:
    v = src.totals.get(name)
    return NA if v is None else f"{v:.0f}"


def loop_panel(src: RunSource) -> Text:
    state, line = src.status()
    p = src.percentiles("compute_us", (50, 99))
    cycle, t = src.value("cycle"), src.value("t")
    text = Text()
    text.append(f"cycle {_num(cycle, '{:.0f}')}   t {_num(t, '{:.3f}')} s   ")
    p50, p99 = p if p else (None, None)
    text.append(f"compute p50 {_num(p50, '{:.1f}')} µs  p99 {_num(p99, '{:.1f}')} µs   ")
    text.append(f"overruns {_total(src, 'overrun')}   rows {src.rows}\n")
    style = {"running": "bold green", "completed": "bold", "tripped": "bold white on red",
             "gone": "bold red", "waiting": "dim"}[state]
    text.append(f"supervisor: {state.upper()}", style=style)
    if state in ("tripped", "completed", "gone"):
        text.append(f"   {line}", style=style if state != "completed" else "")
    if src.error:
        text.append(f"\nrecord: {src.error}", style="red")
    return text


def plots_panel(src: RunSource, width: int = 40) -> Table:
    table = Table(title=f"last {src.window_s:g} s", expand=True)
    table.add_column("series", no_wrap=True)
    table.add_column("plot", no_wrap=True)
    table.add_column("scale (low .. high)", no_wrap=True)
    table.add_column("now", no_wrap=True)
    for i in range(1, src.n_joints + 1):
        q, qd = src.series(f"q{i}"), src.series(f"qd{i}")
        err = None if q is None or qd is None else np.degrees(q - qd)
        table.add_row(f"err{i}_deg", sparkline(err, width), sparkline_scale(err, width),
                      _num(None if err is None else float(err[-1])))
    for i in range(1, src.n_joints + 1):
        tau = src.series(f"tau{i}")
        table.add_row(f"tau{i}_Nm", sparkline(tau, width), sparkline_scale(tau, width),
                      _num(None if tau is None else float(tau[-1])))
    return table


def bus_panel(stats: BusStats, title: str) -> Table:
    """`rig monitor --bus`: what the listen-only bus shows, node by node."""
    table = Table(title=title, expand=True)
    for col in ("node", "kind", "state", "heartbeat age s", "frames/s", "frames", "missing", "stale",
                "faults"):
        table.add_column(col)
    table.add_row("host", "HOST", "-", "-", f"{stats.host.rate(stats.now, stats.window):.0f}",
                  str(stats.host.total), "-", "-", "-")
    for node in sorted(stats.nodes):
        st = stats.nodes[node]
        table.add_row(str(node), st.kind, st.state or NA, _num(st.heartbeat_age(stats.now), "{:.3f}"),
                      f"{st.rate(stats.now, stats.window):.0f}", str(st.total), str(st.missing),
                      str(st.stale), ",".join(st.faults[-3:]) or "-")
    load = stats.load()
    table.caption = (f"{stats.rate():.0f} frames/s, load {_pct(load)} %, "
                     f"SYNC {stats.syncs}, error frames {stats.error_frames}, unknown ids {stats.unknown}, "
                     f"undecodable {stats.undecodable}")
    return table


def dashboard_text(src: RunSource, width: int = 120) -> str:
    """Every panel as plain text, one after the other (the tests read this)."""
    parts: Sequence[RenderableType] = (loop_panel(src), joints_panel(src), wrench_panel(src),
                                       nodes_panel(src), plots_panel(src))
    return "\n".join(plain(p, width) for p in parts)
