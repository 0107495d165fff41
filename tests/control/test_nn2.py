"""Why NN2 uses more torque than NN1 here (Table 4 has the opposite), as a test of the reading we keep.

Our reading (Table 3's ρ as a divisor, the printed weights on xe in SI units, Θ(0) = 0) makes eq. (13) an
integral loop on x2 whose resonance, for the neural regressor, sits inside the disturbance's band (0.9 to
1.8 Hz), lightly damped; the fuzzy regressor's sits below it. Moving NN2's loop out of the band (ρ ten times
larger) puts its E[τ] below NN1's, as in Table 4. Numbers: bench/nn2.py, docs/control.md.
"""

from __future__ import annotations

import numpy as np
import pytest

from rig.control import make_controller
from rig.control.adaptation import loop_resonance
from rig.control.approximators import make_approximator
from rig.loading import load_config
from rig.model.constraint import LineConstraint
from rig.model.dynamics import PlanarArm
from rig.model.indices import performance_indices
from rig.model.reference import JointReference
from rig.model.rule import RuleDynamics
from sim_backend.plant import ConstrainedPlant

BAND_HZ = (0.9, 1.8)  # task.disturbance.frequencies_hz of the default config


def _resonance(cfg, kind: str) -> tuple[float, float]:
    """loop_resonance with |ξ|²|L|² and A_L averaged along the reference (zero error: ξ at the reference)."""
    c = cfg.control
    con = LineConstraint.from_config(cfg)
    ref = JointReference.from_config(cfg, con)
    dyn = RuleDynamics(PlanarArm.from_config(cfg, true_plant=True), con)
    approx = make_approximator(kind, c.neural, c.fuzzy)
    gains, inertia = [], []
    for t in np.linspace(0.0, cfg.task.trajectory.duration, 201):
        q1, dq1, ddq1 = ref.q1(float(t))
        xi = approx.features(q1, dq1, q1, dq1, ddq1)
        tr = dyn.terms(q1)
        ell = np.array([1.0, tr.d1 - 1.0, -tr.d1])
        gains.append(float(xi @ xi) * float(ell**2 @ (1.0 / np.array(c.rho))))
        inertia.append(tr.a_l)
    return loop_resonance(float(np.mean(gains)), float(np.mean(inertia)), c.k0)


def test_neural_loop_resonates_inside_the_disturbance_band_and_fuzzy_below_it():
    cfg = load_config()
    assert tuple(sorted(cfg.task.disturbance.frequencies_hz))[::2] == BAND_HZ
    f_nn, zeta_nn = _resonance(cfg, "neural")
    f_fs, zeta_fs = _resonance(cfg, "fuzzy")
    assert BAND_HZ[0] < f_nn < BAND_HZ[1] and zeta_nn < 0.2, (f_nn, zeta_nn)  # measured 1.50 Hz, 0.11
    assert f_fs < BAND_HZ[0], (f_fs, zeta_fs)  # measured 0.67 Hz, 0.24
    slow = cfg.model_copy(update={"control": cfg.control.model_copy(update={"rho": (7.5, 7.5, 7.5)})})
    assert _resonance(slow, "neural")[0] < BAND_HZ[0]  # √10 lower: 0.48 Hz


def _e_tau(cfg, name: str) -> float:
    """E[τ] of the Section 7 run on the true plant, the controller fed the true state (bench/nn2.py)."""
    plant = ConstrainedPlant(cfg)
    ctrl = make_controller(cfg, name)
    dt = cfg.timing.period
    steps = round(cfg.task.trajectory.duration / dt) + 1
    t, q, qd, tau = np.empty(steps), np.empty((steps, 3)), np.empty((steps, 3)), np.empty((steps, 3))
    for k in range(steps):
        s = plant.state
        out = ctrl.update(s.t, s.q, s.dq, s.wrench, dt)
        t[k], q[k], qd[k], tau[k] = s.t, s.q, out.qd, out.tau
        plant.step(out.tau, dt)
    return performance_indices(t, q, qd, tau, np.zeros((steps, 2)))["E_tau_Nms"]


@pytest.mark.parametrize(("rho", "nn2_above_nn1"), [(0.75, True), (7.5, False)])
def test_nn2_torque_against_nn1_follows_the_loop(rho, nn2_above_nn1):
    """Table 3's ρ (ours): NN2 > NN1 in E[τ] (bench: 0.853 vs 0.664). ρ × 10: NN2 < NN1 (0.493 vs 0.567),
    the paper's order. The gaps are > 10 % of E[τ], far above the run's determinism (bit for bit)."""
    base = load_config()
    cfg = base.model_copy(update={"control": base.control.model_copy(update={"rho": (rho, rho, rho)})})
    nn2, nn1 = _e_tau(cfg, "nn2"), _e_tau(cfg, "nn1")
    assert (nn2 > 1.1 * nn1) if nn2_above_nn1 else (nn2 < 0.95 * nn1), (nn2, nn1)
