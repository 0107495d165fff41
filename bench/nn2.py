"""Why NN2 (Case 2, neural) uses more torque than NN1 here, and less in Table 4: each open choice, measured.

Run: .venv/bin/python bench/nn2.py

The paper leaves open how the network's input is scaled, how Θ starts, whether ρ multiplies or divides
in eq. (13), and M_θ. Each row changes one of them from our reading and runs the Section 7 experiment
on the simulated plant (sim_backend.plant, τd on) with the controller fed the TRUE q, q̇ and wrench (no
encoder, DAQ or estimator: the choice's own effect), 4 s at the config's rate. Printed per row: L2[x̃],
E[τ] split into τ∥ = L(Lᵀτ)/(LᵀL), the least torque that makes the same motion, and τ⊥ = τ − τ∥, which
only presses on the rule (Lᵀτ⊥ = 0, so τ⊥ = Jcᵀμ), E[λ] and the final ‖Θ‖ for NN2 and NN1, and the
NN2/NN1 ratio of E[τ] (paper: 0.4318 / 0.6564 =
0.66). Rows:
- ours: input in rad, rad/s, rad/s² with the printed weights; Θ = 0; ρ read as a divisor (rate 1/ρ);
- input in degrees (the same weights on xe in deg, deg/s, deg/s²: a rig's encoder units);
- ρ as a multiplier (rate ρ) and ρ ×10, ×100 as divisor (slower) or multiplier (faster adaptation);
- M_θ small enough to bind;
- warm start: Θ carried over from the previous of five consecutive runs (Table 4 is a mean of five);
  the row gives the fifth run.
"""

from __future__ import annotations

import math

import numpy as np

from rig.config import RigConfig
from rig.control import make_controller
from rig.loading import load_config
from rig.model.constraint import LineConstraint
from rig.model.dynamics import PlanarArm
from rig.model.indices import performance_indices
from rig.model.rule import RuleDynamics
from sim_backend.plant import ConstrainedPlant

DEG = 180.0 / math.pi


def with_control(cfg: RigConfig, **update: object) -> RigConfig:
    return cfg.model_copy(update={"control": cfg.control.model_copy(update=update)})


def run(cfg: RigConfig, name: str, theta0: np.ndarray | None = None) -> tuple[dict[str, float], np.ndarray]:
    """One experiment; returns Table 4's indices with ‖Θ‖ at the end, and the final Θ."""
    plant = ConstrainedPlant(cfg)
    ctrl = make_controller(cfg, name)
    if theta0 is not None:
        ctrl.adaptive.set_theta(theta0)
    con = LineConstraint.from_config(cfg)
    dt = cfg.timing.period
    steps = round(cfg.task.trajectory.duration / dt) + 1
    t = np.empty(steps)
    q = np.empty((steps, 3))
    qd = np.empty_like(q)
    tau = np.empty_like(q)
    lam = np.empty((steps, 2))
    dyn = RuleDynamics(PlanarArm.from_config(cfg), con)
    moving = np.empty_like(q)  # the part of τ along L: the least torque that makes the same motion
    for k in range(steps):
        s = plant.state
        out = ctrl.update(s.t, s.q, s.dq, s.wrench, dt)
        t[k], q[k], qd[k], tau[k] = s.t, s.q, out.qd, out.tau
        lam[k] = s.wrench[0], s.wrench[5]  # λ = [Fx, Mz] as Table 4 sums it
        d1 = dyn.terms(float(s.q[0])).d1
        ell = np.array([1.0, d1 - 1.0, -d1])
        moving[k] = ell * (ell @ out.tau) / (ell @ ell)
        plant.step(out.tau, dt)
    m = performance_indices(t, q, qd, tau, lam, con)
    m["theta_norm"] = ctrl.adaptive.norm
    # τ = τ∥ + τ⊥: τ∥ = L (Lᵀτ)/(LᵀL) moves the arm; τ⊥ = Jcᵀμ (Lᵀτ⊥ = 0) only presses on the rule
    m["E_tau_moving"] = performance_indices(t, q, qd, moving, lam, con)["E_tau_Nms"]
    m["E_tau_pressing"] = performance_indices(t, q, qd, tau - moving, lam, con)["E_tau_Nms"]
    return m, ctrl.adaptive.theta.copy()


def rows(cfg: RigConfig) -> list[tuple[str, RigConfig, int]]:
    c = cfg.control
    rho = c.rho
    deg_w = tuple(w * DEG for w in c.neural.input_weights)
    degrees = with_control(cfg, neural=c.neural.model_copy(update={"input_weights": deg_w}))
    return [
        ("ours (rad, Θ0 = 0, 1/ρ)", cfg, 1),
        ("input in degrees", degrees, 1),
        ("ρ as a multiplier", with_control(cfg, rho=tuple(1.0 / r for r in rho)), 1),
        ("ρ ×10 (slower)", with_control(cfg, rho=tuple(10 * r for r in rho)), 1),
        ("ρ ÷10 (faster)", with_control(cfg, rho=tuple(r / 10 for r in rho)), 1),
        ("ρ ÷100 (faster)", with_control(cfg, rho=tuple(r / 100 for r in rho)), 1),
        ("M_θ = 0.05", with_control(cfg, m_theta=0.05), 1),
        ("warm start, 5th of 5", cfg, 5),
        ("degrees + warm, 5th", degrees, 5),
    ]


def main() -> None:
    cfg = load_config()
    print(f"{'choice':<26} {'NN2 L2':>8} {'NN2 Eτ':>8} {'τ∥':>6} {'τ⊥':>6} {'NN2 Eλ':>8} {'‖Θ‖':>7} "
          f"{'NN1 L2':>8} {'NN1 Eτ':>8} {'τ∥':>6} {'τ⊥':>6} {'‖Θ‖':>7} {'Eτ 2/1':>7}")
    paper = 0.4318 / 0.6564
    for label, c, repeats in rows(cfg):
        res = {}
        for name in ("nn2", "nn1"):
            theta = None
            for _ in range(repeats):
                m, theta = run(c, name, theta)
            res[name] = m
        a, b = res["nn2"], res["nn1"]
        print(f"{label:<26} {a['L2_rad']:>8.4f} {a['E_tau_Nms']:>8.3f} {a['E_tau_moving']:>6.3f} "
              f"{a['E_tau_pressing']:>6.3f} {a['E_lambda']:>8.3f} {a['theta_norm']:>7.3f} "
              f"{b['L2_rad']:>8.4f} "
              f"{b['E_tau_Nms']:>8.3f} {b['E_tau_moving']:>6.3f} {b['E_tau_pressing']:>6.3f} "
              f"{b['theta_norm']:>7.3f} {a['E_tau_Nms'] / b['E_tau_Nms']:>7.3f}", flush=True)
    print(f"paper: NN2/NN1 E[τ] = {paper:.3f}; L2 NN2 0.1026, NN1 0.0780 (paper's unit 'm')")


if __name__ == "__main__":
    main()
