"""Wall time of the full Section 7 experiment in lockstep, per controller, and the host compute per cycle.

Run: .venv/bin/python bench/experiment.py [--repeats N]
Real-time factor = simulated seconds / wall seconds (goal >= 10 for every controller). Host compute is the
per-cycle work between receiving the state and sending the torques (estimation + controller + encode), as
recorded in each run's samples, plus the decode cost measured inside the HAL (goal: FS1 median < 100 µs).
"""

from __future__ import annotations

import argparse
import platform
import statistics
import tempfile
import time

from rig.config import load_config
from rig.experiment.runner import run_experiment
from rig.experiment.table4 import CONTROLLERS, LABELS


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    cfg = load_config()
    sim_s = cfg.task.trajectory.duration
    print(f"machine: {platform.machine()}, {platform.python_implementation()} {platform.python_version()}")
    print(f"experiment: {sim_s} s at {cfg.timing.rate_hz:.0f} Hz, lockstep over python-can virtual; "
          f"median of {args.repeats}")
    print(f"{'controller':<10} {'wall s':>8} {'RT factor':>10} {'compute µs':>11} {'p90 µs':>8}")
    with tempfile.TemporaryDirectory() as tmp:
        for name in CONTROLLERS:
            walls, medians, p90s = [], [], []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                result = run_experiment(cfg, controller=name, out=tmp)
                walls.append(time.perf_counter() - t0)
                medians.append(result.metrics["compute_us_median"])
                p90s.append(result.metrics.get("compute_us_p90", float("nan")))
                if not result.stop.ok:
                    print(f"  {name}: {result.stop.line()}")
            wall = statistics.median(walls)
            med, p90 = statistics.median(medians), statistics.median(p90s)
            print(f"{LABELS[name]:<10} {wall:>8.2f} {sim_s / wall:>10.1f} {med:>11.1f} {p90:>8.1f}")


if __name__ == "__main__":
    main()
