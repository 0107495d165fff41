"""CPU cost of the simulated plant, in s of CPU per simulated s (median of repeats), and its accuracy.

Cost: one simulated second at the control rate of configs/uarm.yaml, the feed-forward torque of the
reference precomputed (so only the plant is timed), the disturbance on; stepping only, then also reading
`state_values` every period (the flat floats the simulated nodes read at each SYNC), then `state` (the
PlantState of arrays, made from them when someone asks). Goal: < 0.02.
Accuracy: the same 4 s open-loop run against a 32-substep reference, for 1, 2 and 4 substeps: how far
q1 and λ move when the integrator is coarser (compare: encoder step 6.4e-5 rad, DAQ step ~1.5e-4 N in λ1).
    .venv/bin/python bench/plant.py
"""

from __future__ import annotations

import time

import numpy as np

from rig.loading import load_config
from sim_backend.plant import ConstrainedPlant

REPEATS = 7


def commands(plant: ConstrainedPlant, n: int, dt: float) -> list[np.ndarray]:
    out = []
    for k in range(n):
        q, dq, ddq = plant.reference((k + 0.5) * dt)
        out.append((plant.arm.inverse_dynamics(q, dq, ddq) + plant.friction_torque(dq)) / plant.torque_gain)
    return out


def cost(plant: ConstrainedPlant, taus: list[np.ndarray], dt: float, read: str | None) -> float:
    samples = []
    for _ in range(REPEATS):
        plant.reset()
        start = time.process_time()
        for tau in taus:
            plant.step(tau, dt)
            if read is not None:
                getattr(plant, read)  # the read is what is timed
        samples.append(time.process_time() - start)
    return float(np.median(samples)) / (len(taus) * dt)


def accuracy(cfg, substeps: int, taus: list[np.ndarray], dt: float) -> tuple[np.ndarray, np.ndarray]:
    plant = ConstrainedPlant(cfg)
    plant.substeps = substeps
    q1, lam = [], []
    for tau in taus:
        plant.step(tau, dt)
        q1.append(plant.state.q[0])
        lam.append(plant.state.lam)
    return np.array(q1), np.array(lam)


def main() -> None:
    cfg = load_config()
    dt = cfg.timing.period
    plant = ConstrainedPlant(cfg)
    one_second = commands(plant, round(1.0 / dt), dt)
    print(f"plant at {cfg.timing.rate_hz:g} Hz, RK4, substeps from the config = {cfg.plant.substeps}")
    print("substeps   step only   + state_values   + state   (s CPU per simulated s, median of 7)")
    for sub in sorted({1, 2, 4, cfg.plant.substeps}):
        plant.substeps = sub
        mark = "  <- config" if sub == cfg.plant.substeps else ""
        bare, flat, arrays = (cost(plant, one_second, dt, read) for read in (None, "state_values", "state"))
        print(f"{sub:8d}   {bare:9.4f}   {flat:14.4f}   {arrays:7.4f}{mark}")
    four_seconds = commands(plant, round(4.0 / dt), dt)
    q_ref, lam_ref = accuracy(cfg, 32, four_seconds, dt)
    print("substeps   max |q1 - q1_ref| rad   max |lam - lam_ref| (N, N·m)   over 4 s vs 32 substeps")
    for sub in (1, 2, 4):
        q1, lam = accuracy(cfg, sub, four_seconds, dt)
        d_lam = np.abs(lam - lam_ref).max(axis=0)
        print(f"{sub:8d}   {np.abs(q1 - q_ref).max():21.2e}   {d_lam[0]:.2e}, {d_lam[1]:.2e}")


if __name__ == "__main__":
    main()
