"""Table 4 on the rigid rule and on compliant ones: which contact stiffness, if any, brings E[λ] near it.

Run: .venv/bin/python bench/contact.py [--stiffness N/m ...] [--controllers nom nn1 ...] [--zeta Z]

Each setting runs the full experiment on the simulated rig (rig.experiment.runner, lockstep: encoder, DAQ
and estimator as in `rig compare`) with plant.contact = rigid, or compliant with the given normal stiffness
k (N/m) and a rotational one kθ = k · ROT_PER_N (N·m/rad), each damped at ζ of critical for the tip's mass.
Printed: Table 4's three indices per controller beside the paper's, the peak |Fx|, and the peak distance
of the tip from the rule.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time

import numpy as np

from rig.config import RigConfig
from rig.experiment.runner import run_experiment
from rig.experiment.table4 import CONTROLLERS, LABELS, PAPER
from rig.loading import load_config

ROT_PER_N = 5e-4  # kθ / k, m²: 50 N·m/rad at 1e5 N/m (a sensor mount ~ 2 cm lever)
TIP_MASS = 1.0  # kg, the order of the arm's effective mass normal to the rule (for the damping)
TIP_INERTIA = 0.1  # kg·m², link 3's effective inertia about z


def contact(cfg: RigConfig, stiffness: float | None, zeta: float) -> RigConfig:
    if stiffness is None:
        c = cfg.plant.contact.model_copy(update={"kind": "rigid"})
    else:
        k_rot = stiffness * ROT_PER_N
        c = cfg.plant.contact.model_copy(update={
            "kind": "compliant",
            "stiffness": stiffness,
            "damping": 2 * zeta * math.sqrt(stiffness * TIP_MASS),
            "rotational_stiffness": k_rot,
            "rotational_damping": 2 * zeta * math.sqrt(k_rot * TIP_INERTIA),
        })
    return cfg.model_copy(update={"plant": cfg.plant.model_copy(update={"contact": c})})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=None)
    parser.add_argument("--stiffness", type=float, nargs="*", default=[1e6, 1e5, 1e4])
    parser.add_argument("--controllers", nargs="*", default=list(CONTROLLERS))
    parser.add_argument("--zeta", type=float, default=0.3, help="damping, fraction of critical")
    args = parser.parse_args()
    base = load_config(args.config)
    print(f"{'contact':<22} {'ctrl':<8} {'L2 rad':>8} {'E[tau]':>8} {'paper':>7} {'E[lam]':>8} {'paper':>7} "
          f"{'E[l1]':>7} {'E[l2]':>7} {'|Fx|max':>8} {'wall s':>6}")
    for k in [None, *args.stiffness]:
        cfg = contact(base, k, args.zeta)
        label = "rigid" if k is None else f"k={k:.0e} N/m z={args.zeta:g}"
        for name in args.controllers:
            with tempfile.TemporaryDirectory() as out:
                t0 = time.perf_counter()
                r = run_experiment(cfg, controller=name, out=out)
                wall = time.perf_counter() - t0
                m = r.metrics
                data = np.genfromtxt(f"{r.folder}/samples.csv", delimiter=",", names=True)
                fx = float(np.nanmax(np.abs(data["Fx"])))
            p = PAPER[name]
            print(f"{label:<22} {LABELS[name]:<8} {m['L2_rad']:>8.4f} {m['E_tau_Nms']:>8.3f} {p[1]:>7.4f} "
                  f"{m['E_lambda']:>8.3f} {p[2]:>7.4f} {m.get('E_lambda_1', math.nan):>7.3f} "
                  f"{m.get('E_lambda_2', math.nan):>7.3f} {fx:>8.3f} {wall:>6.1f}", flush=True)


if __name__ == "__main__":
    main()
