"""Wall time of the full Section 7 experiment in lockstep, per controller, and where each cycle's time goes.

Run: .venv/bin/python bench/experiment.py [--repeats N] [--controllers fs1 nom ...]

1. Split: one run per controller with every component wrapped in a timer (the runner's own loop, not a
   copy of it). Per cycle, median over the run, µs. The simulator answers inside the host's send
   (sim_backend.can_interface, the uarm-sim bus), so its work is timed from inside and taken out of the
   host's figures: "sim" = the channel handling a frame (SimRig.handle: nodes, plant, encode) plus
   queueing its replies. Host compute = the whole cycle minus the simulator's work.
2. Real-time factor: runs without timers, simulated seconds / wall seconds of run_experiment (folder,
   metrics, csv and .mat included; goal >= 10 compiled, >= 4 with the Python fallback), measured with the
   compiled cores and with UARM_PURE_PYTHON=1, each in a process of its own per repeat, the two taking
   turns (so both see the same minutes of the machine), printed side by side with the lowest and highest.
   `compute_us` is the runner's own per-cycle thread CPU time (estimation to write, so it includes the
   simulator's handling of TORQUE_CMD).
The medians depend on the machine's load: the machine figure (bench/machine.py) and a one-call numpy
probe are printed beside them.
"""

from __future__ import annotations

import argparse
import contextlib
import platform
import statistics
import tempfile
import time
from collections.abc import Callable, Iterator

import machine
import numpy as np

from rig.experiment.cycle import Cycle
from rig.experiment.runner import run_experiment
from rig.experiment.table4 import CONTROLLERS, LABELS
from rig.hal import Rig
from rig.loading import load_config
from rig.runlog.record import RecordWriter
from rig.safety import Supervisor
from sim_backend.can_interface import Channel
from sim_backend.simrig import SimRig

# (label, how a cycle's row of timer sums gives it); "iteration" is one Rig.cycle entry to the next.
ROWS: list[tuple[str, Callable[[dict[str, float]], float]]] = [
    ("cycle: host side (SYNC out, 5 frames in, state)", lambda r: r["cycle"] - r["sim:cycle"]),
    ("cycle: sim answers SYNC", lambda r: r["sim:cycle"]),
    ("  of which SimRig.handle (nodes, plant)", lambda r: r["handle:cycle"]),
    ("Cycle.values: estimate, supervise, control, row", lambda r: r["step"]),
    ("  of which supervisor (state + command)", lambda r: r["supervisor"]),
    ("write: host side (TORQUE_CMD out)", lambda r: r["write"] - r["sim:write"]),
    ("write: sim takes TORQUE_CMD", lambda r: r["sim:write"]),
    ("record row (one write)", lambda r: r["row"]),
    ("rest of the runner loop", lambda r: r["iteration"] - sum(r[k] for k in _TOP)),
    ("whole cycle", lambda r: r["iteration"]),
    ("simulator's work", lambda r: r["sim:cycle"] + r["sim:write"]),
    ("host compute (whole cycle - sim)", lambda r: r["iteration"] - r["sim:cycle"] - r["sim:write"]),
]
_TOP = ("cycle", "step", "write", "row")
_KEYS = (*_TOP, "supervisor", "sim:cycle", "sim:write", "handle:cycle", "handle:write", "iteration")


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
        wrap(Channel, "transmit", None, sim="sim")
        wrap(SimRig, "handle", None, sim="handle")
        wrap(Cycle, "values", "step")  # the estimator and controller may be compiled: timed as a whole
        wrap(Supervisor, "check_state", "supervisor")
        wrap(Supervisor, "check_command", "supervisor")
        wrap(RecordWriter, "append", "row")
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


def rt_rows(cfg, names: list[str], repeats: int, tmp: str) -> None:
    """One process's side: a line per controller,
    RT <name> <wall> <cycles> <compute median> <p90> <machine figure after its runs> <cores>."""
    from rig.experiment.runner import cores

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
        print(f"RT {name} {wall:.4f} {cycles} {med:.2f} {p90:.2f} {machine.figure_us():.1f} {cores('sim')}",
              flush=True)


def rt_table(names: list[str], repeats: int) -> None:
    """The compiled cores and the Python fallback, each in a process of its own, side by side.

    The two sides take turns, one process each per repeat (every controller once), so both are measured
    in the same minutes of this VM, whose speed moves by up to 1.8x between them."""
    import os
    import subprocess
    import sys

    sim_s = load_config().task.trajectory.duration
    sides = (("compiled", {}), ("fallback", {"UARM_PURE_PYTHON": "1"}))
    got: dict[str, dict[str, list[list[str]]]] = {label: {} for label, _ in sides}
    for _ in range(repeats):
        for label, env in sides:
            proc = subprocess.run([sys.executable, __file__, "--rt-only", "--repeats", "1",
                                   "--controllers", *names], capture_output=True, text=True, timeout=3000,
                                  env={**os.environ, **env})
            for ln in proc.stdout.splitlines():
                if ln.startswith("RT "):
                    got[label].setdefault(ln.split()[1], []).append(ln.split(maxsplit=7))
            if proc.returncode:
                print(f"{label}: failed: {proc.stderr.strip()[-400:]}")
    for label, _ in sides:
        rows = next(iter(got[label].values()), None)
        print(f"{label}: cores {rows[0][7] if rows else '?'}")
    print(f"\nreal-time factor, 4 s / wall s of a whole run (folder included), median of {repeats} "
          f"(numpy probe {probe_us():.2f} µs); in brackets the lowest and highest")
    print(f"{'controller':<10} {'compiled':>18} {'fallback':>16} {'ratio':>6}   {'µs/cycle c/f':>14} "
          f"{'compute µs c/f':>16} {'timeit µs c/f':>14}")

    def med(rows: list[list[str]], i: int) -> float:
        return statistics.median(float(r[i]) for r in rows)

    for name in names:
        c, f = got["compiled"].get(name), got["fallback"].get(name)
        if not c or not f:
            print(f"{LABELS[name]:<10} missing")
            continue
        wc, wf = med(c, 2), med(f, 2)
        n = int(c[0][3])
        rc, rf = sorted(sim_s / float(r[2]) for r in c), sorted(sim_s / float(r[2]) for r in f)
        print(f"{LABELS[name]:<10} {sim_s / wc:>6.2f} ({rc[0]:5.2f}-{rc[-1]:5.2f}) "
              f"{sim_s / wf:>5.2f} ({rf[0]:4.2f}-{rf[-1]:4.2f}) {wf / wc:>6.2f}   "
              f"{wc / n * 1e6:>6.0f}/{wf / n * 1e6:<7.0f} {med(c, 4):>7.1f}/{med(f, 4):<8.1f} "
              f"{med(c, 6):>6.1f}/{med(f, 6):<7.1f}")
    print("goals: >= 10x real time compiled, >= 4x with the Python fallback; timeit: the machine figure "
          "taken after each controller's runs (this VM's speed moves by up to 1.8x within minutes)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--controllers", nargs="+", choices=CONTROLLERS, default=list(CONTROLLERS))
    parser.add_argument("--no-split", action="store_true", help="only the real-time factors")
    parser.add_argument("--rt-only", action="store_true", help=argparse.SUPPRESS)  # one side of rt_table
    args = parser.parse_args()
    cfg = load_config()
    if args.rt_only:
        with tempfile.TemporaryDirectory() as tmp:
            run_experiment(cfg, controller=args.controllers[0], out=tmp, duration=0.1)  # imports, caches
            rt_rows(cfg, args.controllers, args.repeats, tmp)
        return
    print(f"machine: {platform.machine()}, {platform.python_implementation()} {platform.python_version()}; "
          f"{machine.line()}")
    print(f"experiment: {cfg.task.trajectory.duration} s at {cfg.timing.rate_hz:.0f} Hz, lockstep over "
          "the in-process uarm-sim bus")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run_experiment(cfg, controller=args.controllers[0], out=tmp)  # imports and first-run caches
        print(f"first run in this process ({LABELS[args.controllers[0]]}, lazy imports included): "
              f"{time.perf_counter() - t0:.2f} s")
        if not args.no_split:
            split_table(cfg, args.controllers, tmp)
    rt_table(args.controllers, args.repeats)
    print(f"machine after: {machine.line()}")


if __name__ == "__main__":
    main()
