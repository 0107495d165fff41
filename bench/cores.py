"""What each compiled core buys: a lockstep run with every core compiled, then with one at a time in Python.

    .venv/bin/python bench/cores.py [--repeats N] [--controller fs1] [--duration S]

One process runs the same experiment (the in-process uarm-sim bus, lockstep) with every component of
firmware_protocol.cores compiled, then with each component alone forced to its Python reference
(cores.forcing), then with all of them in Python; the configurations take turns, repeat by repeat, so the
machine's load slows them alike. For each it prints medians of: the loop's wall time per cycle (the
runner's _step: state in, estimate, supervise, control, write, record row, bus.log lines), the end of the
run (finish: samples.csv, samples.mat, metrics.json) and the whole run_experiment call. A core's share is
what its Python reference adds to the all-compiled figure, as a fraction of the figure with that core in
Python: the part of that cycle (or run) the C takes away.

The framing core serves the serial transports only; a lockstep run over the uarm-sim bus frames nothing,
so its row is ~0 here by construction (bench/framing.py measures it per frame).
"""

from __future__ import annotations

import argparse
import platform
import statistics
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager, nullcontext
from typing import Any

import machine

from firmware_protocol import cores
from rig.experiment import runner
from rig.loading import load_config

Timings = dict[str, list[float]]


@contextmanager
def timed(cls: type, name: str, into: list[float]) -> Iterator[None]:
    """cls.name wrapped: each call's wall time appended to `into` (s)."""
    original = getattr(cls, name)

    def wrapper(self: Any, *args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return original(self, *args, **kwargs)
        finally:
            into.append(time.perf_counter() - t0)

    setattr(cls, name, wrapper)
    try:
        yield
    finally:
        setattr(cls, name, original)


def one_run(cfg: Any, controller: str, out: str, duration: float | None,
            forcing: Callable[[], Any]) -> tuple[float, float, float]:
    """(loop µs per cycle, finish s, whole run s) of one run under `forcing`."""
    step: list[float] = []
    end: list[float] = []
    with forcing(), timed(runner._Loop, "_step", step), timed(runner._Loop, "finish", end):
        t0 = time.perf_counter()
        result = runner.run_experiment(cfg, controller=controller, out=out, duration=duration)
        wall = time.perf_counter() - t0
    if not result.stop.ok:
        raise SystemExit(f"bench/cores.py: the run stopped: {result.stop.line()}")
    return step[0] / result.cycles * 1e6, sum(end), wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--controller", default="fs1")
    parser.add_argument("--duration", type=float, default=None, help="s of simulated time (the task's)")
    args = parser.parse_args()
    cfg = load_config()
    built = [name for name in cores.COMPONENTS if cores.built(name)]
    configs: dict[str, Callable[[], Any]] = {
        "all compiled": (lambda: cores.forcing("compiled", *built)) if built else nullcontext}
    for name in cores.COMPONENTS:
        alone = (lambda n=name: cores.forcing("python", n)) if name in built else nullcontext
        configs[f"{name} in Python"] = alone
    configs["all in Python"] = lambda: cores.forcing("python")
    print(f"machine: {platform.machine()}, {platform.python_implementation()} {platform.python_version()}; "
          f"{machine.line()}")
    sim_s = args.duration or cfg.task.trajectory.duration
    print(f"experiment: {args.controller}, {sim_s} s at {cfg.timing.rate_hz:.0f} Hz, lockstep over the "
          f"in-process uarm-sim bus; median of {args.repeats}; not built: "
          f"{', '.join(n for n in cores.COMPONENTS if n not in built) or 'none'}")
    got: dict[str, Timings] = {label: {"loop": [], "finish": [], "wall": []} for label in configs}
    with tempfile.TemporaryDirectory() as tmp:
        one_run(cfg, args.controller, tmp, 0.1, configs["all compiled"])  # imports and first-run caches
        for _ in range(args.repeats):
            for label, forcing in configs.items():
                loop, end, wall = one_run(cfg, args.controller, tmp, args.duration, forcing)
                got[label]["loop"].append(loop)
                got[label]["finish"].append(end)
                got[label]["wall"].append(wall)
    med = {label: {k: statistics.median(v) for k, v in t.items()} for label, t in got.items()}
    base = med["all compiled"]
    print(f"\n{'':<18} {'µs/cycle':>9} {'share':>6}   {'end s':>6} {'share':>6}   {'run s':>6} {'share':>6} "
          f"{'x real time':>11}")
    for label, m in med.items():
        shares = {k: "" if m is base else f"{(m[k] - base[k]) / m[k]:.0%}" for k in m}
        print(f"{label:<18} {m['loop']:>9.1f} {shares['loop']:>6}   {m['finish']:>6.3f} {shares['finish']:>6}"
              f"   {m['wall']:>6.3f} {shares['wall']:>6} {sim_s / m['wall']:>11.2f}")
    print("share: (figure with that core in Python - all compiled) / figure with it in Python")
    print(f"machine after: {machine.line()}")


if __name__ == "__main__":
    main()
