"""Median µs per call of the host's per-cycle kernel, compiled (rig._ckernel) beside the Python reference.

For each of the five controllers, Controller.update along the reference (q on the constraint with a small
offset so that x2 != 0 and the fuzzy sets move, a varying wrench); then the estimators alone on quantised
angles along the reference, with the rest logic: the default model observer (20 Hz, fed NOM's torque
along the way as the held torque) and Savitzky-Golay (30 ms, degree 2). Both implementations
run in this one process, interleaved repeat by repeat, so a loaded machine slows both alike; the ratio is
python / compiled. The machine figure (`python -m timeit "sum(range(1000))"`) is measured here too.
    .venv/bin/python bench/control.py
"""

from __future__ import annotations

import time

import machine
import numpy as np

from firmware_protocol import cores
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
    """(q, t, τ held): quantised angles along the reference and NOM's torque there."""
    ctrl = make_controller(cfg, "nom", core="python")
    res = 2 * np.pi / cfg.joints[0].encoder.counts_per_joint_rev
    out = []
    for k in range(N):
        t = 0.5 + k * 1e-3
        q, dq, _ = ctrl.reference(t)
        out.append((np.floor(q / res) * res, t, ctrl.update(t, q, dq, np.zeros(6), 1e-3).tau))
    return out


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
    compiled = cores.built("host")
    print(f"kernel: {cores.automatic('host')}")
    print(f"machine: {machine.line()}")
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
        est.reset(*inputs[0][:2])

    py, c = compare(lambda: make_estimator(cfg, core="python"),
                    (lambda: make_estimator(cfg, core="compiled")) if compiled else None, samples, reset)
    print(row("estimator observer (20 Hz, torque)", py, c))
    savgol = cfg.model_copy(update={"estimation": cfg.estimation.model_copy(update={"method": "savgol"})})
    sg_py, sg_c = compare(lambda: make_estimator(savgol, core="python"),
                          (lambda: make_estimator(savgol, core="compiled")) if compiled else None,
                          [s[:2] for s in samples], reset)
    print(row("estimator savgol (30 ms, degree 2)", sg_py, sg_c))
    fs1_py, fs1_c = totals["fs1"]
    print(row("observer + fs1", py + fs1_py, None if c is None else c + fs1_c))


if __name__ == "__main__":
    main()
