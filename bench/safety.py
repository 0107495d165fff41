"""The supervisor's cost per cycle: Supervisor.check on a healthy state (the path every cycle takes).

Run: .venv/bin/python bench/safety.py [--config PATH] [--cycles N] [--repeats R]

Prints the median over R repeats of the mean µs per check for: a healthy cycle with every input given
(state, dq, qd, tau), the same with a command that is clamped, and one frame missing every other cycle;
each with the compiled all-clear screen in front of the checks and with the Python checks alone, measured
in turn in the same run (a missing frame is not all clear: the screen hands that cycle to the Python
checks, so that row shows what declining costs). The inputs are the loop's: the state's numpy arrays, and
dq, qd, tau as tuples of floats (what the kernel's update_values gives).
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numpy as np

from rig.hal.state import FrameCounts, NodeStatus, RigState
from rig.loading import load_config
from rig.safety import Supervisor


def healthy_state(cfg, **fields) -> RigState:
    n = cfg.n_joints
    nodes = tuple(
        NodeStatus(name=name, node_id=nid, state=2, enabled=True, brake=False, fault=False, watchdog=False,
                   heartbeat_age=0.01, last_fault=None)
        for name, nid in [(j.name, j.node_id) for j in cfg.joints] + [("daq", cfg.sensor.node_id)]
    )
    base = dict(cycle=0, t=0.0, counter=0, q=np.full(n, 0.1), counts=np.zeros(n),
                daq_counts=np.zeros(6, dtype=np.int64), forces=np.zeros(6), wrench=np.full(6, 0.01),
                wrench_valid=True, saturated=np.zeros(6, dtype=bool), nodes=nodes, missing=(), stale=(),
                faults=(), totals=FrameCounts(), overruns=0)
    base.update(fields)
    return RigState(**base)


def per_check_us(cfg, states: list[RigState], tau: tuple[float, ...], cycles: int, repeats: int,
                 core: str) -> float:
    """States are used in turn (one missing frame every other cycle never trips)."""
    n = cfg.n_joints
    dq, qd = (0.2,) * n, (0.1005,) * n
    means = []
    for _ in range(repeats):
        sup = Supervisor(cfg, core=core)
        start = time.perf_counter()
        for k in range(cycles):
            if (trip := sup.check(states[k % len(states)], dq, qd, tau)) is not None:
                raise SystemExit(f"bench state tripped the supervisor ({trip.line()}): fix the bench")
        means.append((time.perf_counter() - start) / cycles * 1e6)
    return statistics.median(means)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config")
    ap.add_argument("--cycles", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    cfg = load_config(args.config)
    print(f"python {platform.python_version()}, numpy {np.__version__}, "
          f"{args.cycles} checks x {args.repeats} repeats")
    # Two states in turn, their DAQ codes apart as live noise makes them (a frozen channel would trip).
    healthy = [healthy_state(cfg), healthy_state(cfg, daq_counts=np.arange(1, 7, dtype=np.int64))]
    cases = [
        ("healthy cycle", healthy, (0.1, -0.2, 0.05)),
        ("clamped command", healthy, (5.0, -0.2, 0.05)),
        ("a frame missing 1:2", [healthy_state(cfg, missing=("joint2/ENC_STATE",)), healthy[1]],
         (0.1, -0.2, 0.05)),
    ]
    print(f"{'us per check (median of ' + str(args.repeats) + ')':28s} {'screen':>8s} {'python':>8s}  ratio")
    for label, states, tau in cases:
        screened, python = (per_check_us(cfg, states, tau, args.cycles, args.repeats, core)
                            for core in ("compiled", "python"))
        share = screened * 1e-6 * cfg.timing.rate_hz * 100
        print(f"{label:28s} {screened:8.2f} {python:8.2f}  {python / screened:5.1f}x   "
              f"(screened: {share:.2f} % of the period)")


if __name__ == "__main__":
    main()
