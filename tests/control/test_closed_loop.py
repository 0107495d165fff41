"""The five controllers in closed loop with the simulated plant (true q, q̇, wrench; 1 kHz; 4 s)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rig.model.constraint import LineConstraint
from rig.model.dynamics import PlanarArm
from rig.model.reference import JointReference
from rig.model.rule import RuleDynamics

NAMES = ("nom", "nn1", "nn2", "fs1", "fs2")

# Table 1: the sensor reads |Fx| <= 3 x 14.7 N and |Mz| <= d1 x 14.7 N·m; past that its readings saturate
# and the force loop of eq. (11) would be blind, so a bounded contact force must stay inside them.
FX_RANGE = 44.1
MZ_RANGE = 0.04 * 14.7


def _max_reduced(cfg, f) -> float:
    """max over the reference of |f(t)| sampled at 1 ms."""
    return max(abs(f(t)) for t in np.arange(0.0, cfg.task.trajectory.duration + 1e-9, 1e-3))


def _lt_f0(cfg):
    """t -> Lᵀ F0 along the reference: the whole model that Case 2 must learn."""
    arm, con = PlanarArm.from_config(cfg), LineConstraint.from_config(cfg)
    dyn, ref = RuleDynamics(arm, con), JointReference.from_config(cfg, con)

    def f(t: float) -> float:
        q1, dq1, ddq1 = ref.q1(t)
        terms = dyn.terms(q1)
        f1, f2, f3 = dyn.f0(terms, dq1, ddq1, dq1)
        d1 = terms[3]
        return f1 + (d1 - 1.0) * f2 - d1 * f3

    return f


@pytest.mark.parametrize("name", NAMES)
def test_all_five_stay_stable_in_the_experiment(cfg, disturbed_runs, name):
    """Bounded errors, torques, Θ and contact force with Table 3's gains, the disturbance and model error.

    Bound on x1 from the reduced error dynamics A_L ẋ2 = −(LᵀC_L + k0) x2 + Lᵀω, ẋ1 = −p x1 + x2: two
    first-order lags of unit-area positive impulse response, so |x1| <= max|Lᵀω| / (k0 p) with ω at most
    the disturbance plus all of F (Case 2 starts from nothing; Case 1 and NOM miss only a part of it).
    """
    run = disturbed_runs[name]
    c = cfg.control
    lt_tau_d = np.abs(np.sum(run.L * run.tau_d, axis=1)).max()
    bound = (lt_tau_d + _max_reduced(cfg, _lt_f0(cfg))) / (c.k0 * c.p)
    assert np.all(np.isfinite(run.tau))
    assert np.abs(run.x1).max() < bound
    # no divergence: once the disturbance has faded (< 1 % of its peak after 3 s) the error is no larger
    # than at its peak under the disturbance
    assert np.abs(run.x1[run.window(3.5, 4.0)]).max() <= np.abs(run.x1[run.window(1.0, 3.0)]).max()
    limits = np.array([j.motor.torque_limit for j in cfg.joints])
    assert np.all(np.abs(run.tau) < limits)  # never asks for more than the drives give
    assert run.theta_norm.max() <= c.m_theta * (1 + 1e-12)
    assert np.abs(run.wrench[:, 0]).max() < FX_RANGE and np.abs(run.wrench[:, 5]).max() < MZ_RANGE


def test_nom_on_an_exact_model_tracks_within_one_encoder_count(cfg, exact_model_cfg, run_closed_loop):
    """Plant = nominal model, no disturbance: only the discretisation is left between NOM and the plant.

    Error sources and their size on x1 (the reduced error dynamics as above):
    - zero-order hold: τ is F at the sample, held 1 ms while F moves, an input ≈ ½ dt LᵀḞ; the bound
      max|LᵀḞ| dt / (2 k0 p) is 0.28 N·m/s × 1 ms / (2 × 0.35 × 2.5) ≈ 160 µrad in the worst case, but
      LᵀḞ changes sign within the lags' time constants (A_L/k0 ≈ 0.2-0.7 s, 1/p = 0.4 s) and averages out;
    - the VSC's sgn: each flip moves x2 by at most k‖L‖₁ dt / A_L ≈ 3e-3 × 2.9 × 1e-3 / 0.071 ≈ 1.2e-4
      rad/s, i.e. ~0.1 µrad on x1 in a period;
    - the plant's RK4, one step per 1 ms period (plant.substeps = 1): within 2e-7 rad of a 32-substep run
      (bench/plant.py).
    One encoder count is 2π / (4096 × 24) = 64 µrad: NOM must stay within it (measured ≈ 16 µrad).
    """
    count = 2 * math.pi / (cfg.joints[0].encoder.counts_per_joint_rev)
    run = run_closed_loop(exact_model_cfg, "nom", disturbance=False)
    assert np.abs(run.x1).max() < count
    assert np.abs(run.lam[:, 0]).max() < 0.05  # a frictionless exact model needs no contact force to
    # speak of: what is left is the sgn's chatter, k = 3 mN·m spread over Jcᵀ (~0.02 N)


@pytest.mark.parametrize("name", ["nn1", "fs1"])
def test_case_1_ends_with_a_smaller_tracking_error_than_nom(model_error_runs, name):
    """The default plant's model error (masses +10/10/15 %, inertias +15/15/20 %, viscous and Coulomb
    friction, torque-constant errors of a few %), no disturbance, Table 3's ρ: the estimate of ΔF must
    remove most of NOM's residual error. Over the last second (the learning is done; NOM's error there is
    the steady response to the unmodelled friction and inertia) Case 1 must at least halve NOM's RMS
    error (measured: NOM 4.3 mrad, NN1 0.006 mrad, FS1 0.11 mrad)."""
    nom, case1 = model_error_runs["nom"], model_error_runs[name]
    last = nom.window(3.0, 4.0)
    rms = lambda r: float(np.sqrt(np.mean(r.x1[last] ** 2)))  # noqa: E731
    assert rms(case1) < 0.5 * rms(nom)
    assert np.sqrt(np.mean(case1.x1**2)) < np.sqrt(np.mean(nom.x1**2))  # and over the whole run


def test_projection_holds_the_bound_in_closed_loop(cfg, run_closed_loop):
    """M_θ = 0.01, well under the ‖Θ‖ ≈ 0.08 that NN1 reaches under the disturbance: Θ is driven to
    the ball, slides on it (branch 2 of eq. (13)) and leaves it when the rate points back in (branch 1)."""
    m_theta = 0.01
    small = cfg.model_copy(update={"control": cfg.control.model_copy(update={"m_theta": m_theta})})
    run = run_closed_loop(small, "nn1", disturbance=True, duration=2.5)
    assert run.theta_norm.max() <= m_theta * (1 + 1e-12)
    on_ball = run.theta_norm >= m_theta * (1 - 1e-9)
    assert run.projected.sum() > 100  # branch 2, many times
    assert np.any(on_ball[:-1] & ~run.projected[1:] & ~on_ball[1:])  # branch 1 from the ball: it left
    assert np.all(np.isfinite(run.tau)) and np.abs(run.x1).max() < 0.05  # still tracks (NOM: 27 mrad)
