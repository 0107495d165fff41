"""Wall time of the full Section 7 experiment in lockstep, per controller, and where each cycle's time goes.

Run: .venv/bin/python bench/experiment.py [--repeats N] [--controllers fs1 nom ...]

1. Split: one run per controller with every component wrapped in a timer (the runner's own loop, not a
   copy of it). Per cycle, median over the run, µs. The simulator answers inside the host's send
   (sim_backend.attach.virtual), so its work is timed from inside and taken out of the host's figures:
   "sim" = the attachment handling a frame (SimRig.handle: nodes, plant, encode) plus sending its replies.
   Host compute = the whole cycle minus the simulator's work (goal for FS1: median < 100 µs).
2. Real-time factor: runs without timers, simulated seconds / wall seconds of run_experiment (folder,
   metrics and .mat included; goal >= 10). `compute_us` is the runner's own per-cycle thread CPU time
   (estimation to write, so it includes the simulator's handling of TORQUE_CMD).
The medians depend on the machine's load: a one-call numpy probe is printed beside them.
"""

from __future__ import annotations

import argparse
import contextlib
import platform
import statistics
import tempfile
import time
from collections.abc import Callable, Iterator

import numpy as np

from rig.control.law import Controller
from rig.estimation.base import Estimator
from rig.experiment.runner import run_experiment
from rig.experiment.table4 import CONTROLLERS, LABELS
from rig.hal import Rig
from rig.loading import load_config
from rig.runlog.samples import SampleWriter
from rig.safety import Supervisor
from sim_backend.attach.virtual import VirtualAttachment
from sim_backend.rig import SimRig

# (label, how a cycle's row of timer sums gives it); "iteration" is one Rig.cycle entry to the next.
ROWS: list[tuple[str, Callable[[dict[str, float]], float]]] = [
    ("cycle: host side (SYNC out, 5 frames in, state)", lambda r: r["cycle"] - r["sim:cycle"]),
    ("cycle: sim answers SYNC", lambda r: r["sim:cycle"]),
    ("  of which SimRig.handle (nodes, plant)", lambda r: r["handle:cycle"]),
    ("estimator update", lambda r: r["estimator"]),
    ("supervisor (state + command)", lambda r: r["supervisor"]),
    ("controller update", lambda r: r["controller"]),
    ("write: host side (TORQUE_CMD out)", lambda r: r["write"] - r["sim:write"]),
    ("write: sim takes TORQUE_CMD", lambda r: r["sim:write"]),
    ("sample row", lambda r: r["row"]),
    ("rest of the runner loop", lambda r: r["iteration"] - sum(r[k] for k in _TOP)),
    ("whole cycle", lambda r: r["iteration"]),
    ("simulator's work", lambda r: r["sim:cycle"] + r["sim:write"]),
    ("host compute (whole cycle - sim)", lambda r: r["iteration"] - r["sim:cycle"] - r["sim:write"]),
]
_TOP = ("cycle", "estimator", "supervisor", "controller", "write", "row")
_KEYS = (*_TOP, "sim:cycle", "sim:write", "handle:cycle", "handle:write", "iteration")


class Split:
    """Timers around the loop's components, summed per cycle; a cycle starts at each Rig.cycle call."""

    def __init__(self) -> None:
        self.rows: list[dict[str, float]] = []
        self._row: dict[str, float] | None = None
        self._start = 0.0
        self.parent: str | None = None  # "cycle" or "write" while the host is inside one

    def add(self, key: str, seconds: float) -> None:
        if self._row is not None:
            self._row[key] += seconds

    def begin_cycle(self, now: float) -> None:
        if self._row is not None:
            self._row["iteration"] = now - self._start
            self.rows.append(self._row)
        self._row = dict.fromkeys(_KEYS, 0.0)
        self._start = now

    @contextlib.contextmanager
    def patched(self) -> Iterator[None]:
        pc = time.perf_counter
        split = self
        saved: list[tuple[type, str, object]] = []

        def wrap(cls: type, attr: str, key: str | None, host: str | None = None, sim: str | None = None):
            fn = getattr(cls, attr)
            saved.append((cls, attr, fn))

            def timed(*args, **kwargs):
                if host is not None and host == "cycle":
                    split.begin_cycle(pc())
                outer = split.parent
                if host is not None:
                    split.parent = host
                t0 = pc()
                try:
                    return fn(*args, **kwargs)
                finally:
                    dt = pc() - t0
                    split.parent = outer
                    if sim is not None:
                        if outer is not None:
                            split.add(f"{sim}:{outer}", dt)
                    else:
                        split.add(key, dt)

            setattr(cls, attr, timed)

        wrap(Rig, "cycle", "cycle", host="cycle")
        wrap(Rig, "write", "write", host="write")
        wrap(VirtualAttachment, "_deliver", None, sim="sim")
        wrap(SimRig, "handle", None, sim="handle")
        wrap(Estimator, "update", "estimator")
        wrap(Controller, "update", "controller")
        wrap(Supervisor, "check_state", "supervisor")
        wrap(Supervisor, "check_command", "supervisor")
        wrap(SampleWriter, "write", "row")
        try:
            yield
        finally:
            for cls, attr, fn in reversed(saved):
                setattr(cls, attr, fn)
            self._row = None


def probe_us() -> float:
    """One tiny numpy call's median cost: the machine's load, printed beside the figures."""
    a, pc, ts = np.ones(3), time.perf_counter, []
    for _ in range(2000):
        t0 = pc()
        np.abs(a)
        ts.append(pc() - t0)
    return statistics.median(ts) * 1e6


def split_table(cfg, names: list[str], tmp: str) -> None:
    medians: dict[str, list[float]] = {}
    for name in names:
        split = Split()
        with split.patched():
            run_experiment(cfg, controller=name, out=tmp)
        rows = split.rows[1:]  # the first cycle also warms caches
        medians[name] = [statistics.median(f(r) for r in rows) * 1e6 for _, f in ROWS]
    print(f"\nsplit per cycle, median µs (one timed run each; numpy probe {probe_us():.2f} µs)")
    print(f"{'component':<50}" + "".join(f"{LABELS[n]:>9}" for n in names))
    for i, (label, _) in enumerate(ROWS):
        print(f"{label:<50}" + "".join(f"{medians[n][i]:>9.1f}" for n in names))
    print("goals: host compute < 100 µs (FS1); whole cycle <= 100 µs (10x real time)")


def rt_table(cfg, names: list[str], repeats: int, tmp: str) -> None:
    sim_s = cfg.task.trajectory.duration
    print(f"\nreal-time factor, median of {repeats} untimed runs (numpy probe {probe_us():.2f} µs)")
    print(f"{'controller':<10} {'wall s':>8} {'RT factor':>10} {'µs/cycle':>9} {'compute µs':>11} "
          f"{'p90 µs':>8}")
    for name in names:
        walls, medians, p90s, cycles = [], [], [], 1
        for _ in range(repeats):
            t0 = time.perf_counter()
            result = run_experiment(cfg, controller=name, out=tmp)
            walls.append(time.perf_counter() - t0)
            medians.append(result.metrics["compute_us_median"])
            p90s.append(result.metrics.get("compute_us_p90", float("nan")))
            cycles = result.cycles
            if not result.stop.ok:
                print(f"  {name}: {result.stop.line()}")
        wall = statistics.median(walls)
        med, p90 = statistics.median(medians), statistics.median(p90s)
        print(f"{LABELS[name]:<10} {wall:>8.2f} {sim_s / wall:>10.2f} {wall / cycles * 1e6:>9.0f} "
              f"{med:>11.1f} {p90:>8.1f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--controllers", nargs="+", choices=CONTROLLERS, default=list(CONTROLLERS))
    parser.add_argument("--no-split", action="store_true", help="only the real-time factors")
    args = parser.parse_args()
    cfg = load_config()
    print(f"machine: {platform.machine()}, {platform.python_implementation()} {platform.python_version()}")
    print(f"experiment: {cfg.task.trajectory.duration} s at {cfg.timing.rate_hz:.0f} Hz, lockstep over "
          "python-can virtual")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run_experiment(cfg, controller=args.controllers[0], out=tmp)  # imports and first-run caches
        print(f"first run in this process ({LABELS[args.controllers[0]]}, lazy imports included): "
              f"{time.perf_counter() - t0:.2f} s")
        if not args.no_split:
            split_table(cfg, args.controllers, tmp)
        rt_table(cfg, args.controllers, args.repeats, tmp)


if __name__ == "__main__":
    main()
