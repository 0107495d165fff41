"""Median µs per call of the host's per-cycle kernel, compiled (rig._ckernel) beside the Python reference.

For each of the five controllers, Controller.update along the reference (q on the constraint with a small
offset so that x2 != 0 and the fuzzy sets move, a varying wrench); then the default estimator
(Savitzky-Golay, 30 ms, degree 2, with the rest logic) alone, on quantised angles. Both implementations
run in this one process, interleaved repeat by repeat, so a loaded machine slows both alike; the ratio is
python / compiled. The machine figure (`python -m timeit "sum(range(1000))"`) is measured here too.
    .venv/bin/python bench/control.py
"""

from __future__ import annotations

import time
import timeit

import numpy as np

from rig import kernel
from rig.control import VARIANTS, make_controller
from rig.estimation import make_estimator
from rig.loading import load_config

N = 2000  # calls per repeat
REPEATS = 5


def controller_inputs(cfg) -> list[tuple]:
    ctrl = make_controller(cfg, "nom", core="python")
    dt = cfg.timing.period
    states = []
    for k in range(N):
        t = k * dt + 0.5
        q1, dq1, _ = ctrl.reference.q1(t)
        q = ctrl.constraint.full(q1 + 1e-4 * np.sin(7 * t))
        dq = np.array([dq1 + 1e-3 * np.cos(7 * t), 0.0, 0.0])
        states.append((t, q, dq, np.array([0.01 * np.sin(t), 0, 0, 0, 0, 0.001]), dt))
    return states


def estimator_inputs(cfg) -> list[tuple]:
    ctrl = make_controller(cfg, "nom", core="python")
    res = 2 * np.pi / cfg.joints[0].encoder.counts_per_joint_rev
    return [(np.floor(ctrl.reference(0.5 + k * 1e-3)[0] / res) * res, 0.5 + k * 1e-3) for k in range(N)]


def time_calls(make, inputs, reset) -> list[float]:
    """Per-call seconds of one repeat over the inputs, with a fresh object."""
    obj = make()
    reset(obj, inputs)
    update = obj.update
    out = []
    clock = time.perf_counter
    for args in inputs[1:]:
        start = clock()
        update(*args)
        out.append(clock() - start)
    return out


def compare(make_py, make_c, inputs, reset) -> tuple[float, float | None]:
    samples: dict[str, list[float]] = {"python": [], "compiled": []}
    for _ in range(REPEATS):  # interleaved: load on the machine hits both alike
        samples["python"] += time_calls(make_py, inputs, reset)
        if make_c is not None:
            samples["compiled"] += time_calls(make_c, inputs, reset)
    med = {k: float(np.median(v)) * 1e6 if v else None for k, v in samples.items()}
    return med["python"], med["compiled"]


def row(label: str, py: float, c: float | None) -> str:
    if c is None:
        return f"{label:34s}  {py:9.2f}  {'-':>11s}  {'-':>6s}"
    return f"{label:34s}  {py:9.2f}  {c:11.2f}  {py / c:6.1f}"


def main() -> None:
    cfg = load_config()
    compiled = kernel.built()
    machine = min(timeit.repeat("sum(range(1000))", number=2000, repeat=5)) / 2000 * 1e6
    print(f"kernel: {kernel.describe()}")
    print(f"machine: sum(range(1000)) {machine:.1f} us")
    print(f"{'median us per call':34s}  {'python':>9s}  {'compiled':>11s}  {'ratio':>6s}")
    states = controller_inputs(cfg)

    def no_reset(obj, inputs) -> None:
        return None

    totals = {}
    for name in VARIANTS:
        py, c = compare(lambda n=name: make_controller(cfg, n, core="python"),
                        (lambda n=name: make_controller(cfg, n, core="compiled")) if compiled else None,
                        states, no_reset)
        totals[name] = (py, c)
        print(row(f"controller {name}", py, c))
    samples = estimator_inputs(cfg)

    def reset(est, inputs) -> None:
        est.reset(*inputs[0])

    py, c = compare(lambda: make_estimator(cfg, core="python"),
                    (lambda: make_estimator(cfg, core="compiled")) if compiled else None, samples, reset)
    print(row("estimator savgol (30 ms, degree 2)", py, c))
    fs1_py, fs1_c = totals["fs1"]
    print(row("estimator + fs1", py + fs1_py, None if c is None else c + fs1_c))


if __name__ == "__main__":
    main()
