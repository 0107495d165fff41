"""Median µs per Controller.update for each of the five controllers (the 1 ms cycle's controller share).

Runs each controller along the reference (q on the constraint, a small offset so that x2 != 0 and the
fuzzy sets move), 3 x 2000 updates after a warm-up, and prints the median and the 90th percentile.
    .venv/bin/python bench/control.py
"""

from __future__ import annotations

import time

import numpy as np

from rig.control import VARIANTS, make_controller
from rig.loading import load_config


def bench(name: str, cfg, n: int = 2000, repeats: int = 3) -> tuple[float, float]:
    ctrl = make_controller(cfg, name)
    dt = cfg.timing.period
    ts = np.arange(n) * dt
    states = []
    for t in ts:
        q1, dq1, _ = ctrl.reference.q1(t)
        q = ctrl.constraint.full(q1 + 1e-4 * np.sin(7 * t))
        dq = np.array([dq1 + 1e-3 * np.cos(7 * t), 0.0, 0.0])
        states.append((float(t), q, dq, np.array([0.01 * np.sin(t), 0, 0, 0, 0, 0.001])))
    samples = []
    for _ in range(repeats):
        ctrl.reset()
        for t, q, dq, w in states:
            start = time.perf_counter()
            ctrl.update(t, q, dq, w, dt)
            samples.append(time.perf_counter() - start)
    us = np.array(samples[n // 4:]) * 1e6
    return float(np.median(us)), float(np.percentile(us, 90))


def main() -> None:
    cfg = load_config()
    print("controller  median_us  p90_us   (Controller.update, default config)")
    for name in VARIANTS:
        med, p90 = bench(name, cfg)
        print(f"{name:10s}  {med:9.1f}  {p90:6.1f}")


if __name__ == "__main__":
    main()
