"""Issue 23 item 12: a lockstep run with a fault takes about as long as the same run without one.

Run: .venv/bin/python bench/lockstep_faults.py [--repeat N] [--duration S] [--cli]

Each fault kind the embedded simulated rig takes (corrupt is the serial line's) runs through
run_experiment in this process, lockstep, `--repeat` times; prints the median wall time, the cycles run
and the ratio to the same run without the fault over as many cycles (a fault that trips stops the run
early: its baseline is a run of that length). The goal: every ratio at most 1.5.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from rig.experiment.runner import run_experiment  # noqa: E402
from rig.loading import load_config, with_faults  # noqa: E402

FAULTS = ("drop:rate=0.01", "drop:rate=0.2", "delay:rate=0.01,cycles=3", "duplicate:rate=0.01",
          "reorder:rate=0.01", "silent:node=joint2,after=1.0",
          "encoder_jump:node=joint1,counts=5000,after=1.0", "sensor_stuck:channel=1,after=1.0",
          "sensor_saturated:channel=2,after=1.0", "drive_fault:node=joint3,after=1.0", "bus_off:after=1.0",
          "estop:node=joint1,after=1.0")


def timed_cli(fault: str, duration: float | None, out: Path) -> tuple[float, int, str]:
    """`rig run` as the issue timed it: a process, imports and all."""
    code = "import sys; from rig.cli import main; sys.exit(main(sys.argv[1:]))"
    cmd = [sys.executable, "-c", code, "run", "--controller", "nom", "--out", str(out)]
    cmd += ["--fault", fault] if fault else []
    cmd += ["--duration", repr(duration)] if duration is not None else []
    start = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    wall = time.perf_counter() - start
    folder = Path(done.stdout.split("run folder: ", 1)[1].split("\n", 1)[0])
    stop = json.loads((folder / "stop.json").read_text())
    cycles = (stop["cycle"] + 1) if stop["cycle"] is not None else 0
    return wall, cycles, stop["check"] or "completed"


def timed(fault: str, duration: float | None, out: Path) -> tuple[float, int, str]:
    cfg = load_config()
    if fault:
        cfg = with_faults(cfg, [fault])
    start = time.perf_counter()
    result = run_experiment(cfg, controller="nom", backend="sim", out=out, duration=duration)
    return time.perf_counter() - start, result.cycles, result.stop.check or "completed"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per fault (default 3)")
    ap.add_argument("--duration", type=float, help="s of simulated time (default: the trajectory's)")
    ap.add_argument("--cli", action="store_true", help="time `rig run` processes, as the issue did")
    args = ap.parse_args()
    run = timed_cli if args.cli else timed
    with tempfile.TemporaryDirectory() as tmp:
        period = load_config().timing.period
        baselines: dict[int, float] = {}
        worst = 0.0
        for fault in FAULTS:
            runs = [run(fault, args.duration, Path(tmp)) for _ in range(args.repeat)]
            wall = statistics.median(r[0] for r in runs)
            cycles, stop = runs[0][1], runs[0][2]
            if cycles not in baselines:  # the same run, as many cycles, no fault
                baselines[cycles] = statistics.median(
                    run("", (cycles - 1) * period, Path(tmp))[0] for _ in range(args.repeat))
            ratio = wall / baselines[cycles]
            worst = max(worst, ratio)
            base = baselines[cycles]
            print(f"{fault:48s} median {wall:6.3f} s, without {base:6.3f} s, {cycles:5d} cycles, "
                  f"stop {stop:16s} x{ratio:.2f}", flush=True)
    print(f"worst ratio: x{worst:.2f} (goal <= 1.5)")
    return 0 if worst <= 1.5 else 1


if __name__ == "__main__":
    sys.exit(main())
