"""Eq. (14) piece by piece: F0 against the model's reference implementation, the signs on the reduced
dynamics, the five configurations, the reference the controller owns, and its refusal of bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rig.control import VARIANTS, ControlError, make_controller
from rig.model.constraint import LineConstraint
from rig.model.contact import wrench_to_multipliers
from rig.model.dynamics import PlanarArm
from rig.model.reduced import reduced_terms
from rig.model.reference import JointReference
from rig.model.rule import RuleDynamics
from sim_backend.plant import ConstrainedPlant

RNG = np.random.default_rng(3)


def _vertical(cfg):
    return cfg.model_copy(update={"arm": cfg.arm.model_copy(update={"gravity": (0.0, -9.81)})})


@pytest.mark.parametrize("vertical", [False, True])
def test_nominal_f_equals_the_model_reference_implementation(cfg, vertical):
    """F0 = M L a + C_L v + G (eq. (8)) and Jc row 1 of the float fast path, against reduced_terms."""
    if vertical:
        cfg = _vertical(cfg)
    arm, con = PlanarArm.from_config(cfg), LineConstraint.from_config(cfg)
    dyn = RuleDynamics(arm, con)
    ref = JointReference.from_config(cfg, con)
    for t in np.linspace(0.0, 4.0, 9):
        q1 = ref.q1(t)[0] + RNG.normal(scale=0.01)
        dq1, a, v = RNG.normal(scale=0.5, size=3)
        q = con.full(q1)
        dq = con.L(q)[:, 0] * dq1
        r = reduced_terms(arm, con, q, dq)
        expected = r.ML[:, 0] * a + r.C_L[:, 0] * v + r.G
        terms = dyn.terms(q1)
        np.testing.assert_allclose(dyn.f0(terms, dq1, a, v), expected, rtol=1e-11, atol=1e-14)
        np.testing.assert_allclose(dyn.jacobian_row1(terms), con.jacobian(q)[0], rtol=1e-11, atol=1e-14)


def _off_reference(ctrl, t: float, dx: float, ddx: float):
    """A state on the rule, dx rad and ddx rad/s off the reference in q1."""
    qd1, dqd1, _ = ctrl.reference.q1(t)
    q = ctrl.constraint.full(qd1 + dx)
    dq = ctrl.constraint.L(q)[:, 0] * (dqd1 + ddx)
    return q, dq


@pytest.mark.parametrize(("k_vsc", "layer"), [(0.0, 0.0), (0.003, 0.0), (0.003, 0.01)])
@pytest.mark.parametrize("wrench_fx", [0.0, 0.7])
def test_position_and_vsc_terms_make_v_decrease_and_the_force_term_is_invisible(cfg, k_vsc, layer, wrench_fx):
    """V = ½ A_L x2²: V̇ = x2 Lᵀ(τ − F) (skew property), which must be −k0 x2² − k Σ|L_i x2| < 0
    (with a boundary layer w: −k Σ L_i x2 sat(L_i x2 / w), still ≤ 0).

    Holds whatever the force term does (Lᵀ Jcᵀ = 0): a wrench that makes λc ≠ 0 must not change Lᵀτ."""
    update = {"k_vsc": k_vsc, "boundary_layer": layer}
    cfg = cfg.model_copy(update={"control": cfg.control.model_copy(update=update)})
    arm, con = PlanarArm.from_config(cfg), LineConstraint.from_config(cfg)
    # x2 from 2e-4 to 8e-2 rad/s: inside and beyond the 0.01 rad/s boundary layer
    cases = [(0.7, 2e-3, -1e-2), (1.9, -1e-3, 3e-3), (3.2, 5e-4, 4e-3), (2.5, 1e-5, 2e-4), (1.2, 1e-2, 5e-2)]
    for t, dx, ddx in cases:
        ctrl = make_controller(cfg, "nom")
        q, dq = _off_reference(ctrl, t, dx, ddx)
        wrench = np.array([wrench_fx, 0, 0, 0, 0, -0.2 * wrench_fx])
        out = ctrl.update(t, q, dq, wrench, 1e-3)
        qd1, dqd1, ddqd1 = ctrl.reference.q1(t)
        p = cfg.control.p
        r = reduced_terms(arm, con, q, dq)
        F = r.ML[:, 0] * (ddqd1 - p * (dq[0] - dqd1)) + r.C_L[:, 0] * (dqd1 - p * out.x1) + r.G
        L = r.L[:, 0]
        v_dot = out.x2 * float(L @ (out.tau - F))
        s = L * out.x2
        vsc = np.sign(s) if layer == 0 else np.clip(s / layer, -1, 1)
        expected = -cfg.control.k0 * out.x2**2 - k_vsc * float(s @ vsc)
        assert math.isclose(v_dot, expected, rel_tol=1e-9, abs_tol=1e-15)
        assert v_dot < 0.0
        if wrench_fx:
            assert np.abs(out.lambda_c).max() > 0  # the force term is at work ...
        # ... and Jc L = 0: the reduced dynamics do not see it (at the point where Jc and L are taken)
        assert np.abs(con.jacobian(q) @ L).max() < 1e-12


def test_one_step_of_the_exact_plant_loses_energy_as_the_sign_argument_says(cfg, exact_model_cfg):
    """The real thing: from an error state at rest, one 1 ms step of a plant equal to the nominal model
    under NOM's torque changes V = ½ A_L x2² by ≈ dt (−k0 x2² − k Σ|L_i x2|) (to O(dt²))."""
    exact = exact_model_cfg
    plant = ConstrainedPlant(exact, disturbance=False)
    ctrl = make_controller(exact, "nom")
    scalar = RuleDynamics(PlanarArm.from_config(exact), ctrl.constraint)
    q1_0 = ctrl.reference.q1_start
    plant.reset(q1_0 + 1e-3, 0.02)
    dt = 1e-3

    def v_of(s):
        x1 = s.q[0] - q1_0
        x2 = s.dq[0] + cfg.control.p * x1  # the reference is at rest at t <= dt
        return 0.5 * scalar.terms(float(s.q[0]))[0] * x2 * x2, x2, s

    v0, x2, s0 = v_of(plant.state)
    out = ctrl.update(0.0, s0.q, s0.dq, s0.wrench, dt)
    plant.step(out.tau, dt)
    v1, _, _ = v_of(plant.state)
    L = ctrl.constraint.L(s0.q)[:, 0]
    predicted = dt * (-cfg.control.k0 * x2**2 - cfg.control.k_vsc * np.abs(L * x2).sum())
    assert v1 < v0
    # over one step V̇ changes by O(dt) relative (x2 moves by ~k0 dt / A_L ≈ 0.5 % here): 5 % is loose
    assert math.isclose(v1 - v0, predicted, rel_tol=0.05)


def test_the_five_are_one_law_in_five_configurations(cfg):
    assert VARIANTS == {"nom": (None, True), "nn1": ("neural", True), "nn2": ("neural", False),
                        "fs1": ("fuzzy", True), "fs2": ("fuzzy", False)}
    t = 1.2
    q, dq = _off_reference(make_controller(cfg, "nom"), t, 1e-3, 1e-2)
    w = np.zeros(6)
    outs = {name: make_controller(cfg, name).update(t, q, dq, w, 1e-3) for name in VARIANTS}
    f0 = outs["nom"].tau - outs["nn2"].tau  # Θ = 0 on the first call: Case 2 is NOM without F0
    for name in ("nn1", "fs1"):  # Case 1 with Θ = 0 is NOM
        np.testing.assert_allclose(outs[name].tau, outs["nom"].tau, rtol=0, atol=1e-15)
        assert outs[name].theta_norm > 0  # and Θ has started to move
    np.testing.assert_allclose(outs["fs2"].tau, outs["nn2"].tau, rtol=0, atol=1e-15)
    arm, con = PlanarArm.from_config(cfg), LineConstraint.from_config(cfg)
    qd1, dqd1, ddqd1 = JointReference.from_config(cfg, con).q1(t)
    p = cfg.control.p
    x1, dx1 = q[0] - qd1, dq[0] - dqd1
    dyn = RuleDynamics(arm, con)
    expected = dyn.f0(dyn.terms(q[0]), dq[0], ddqd1 - p * dx1, dqd1 - p * x1)
    np.testing.assert_allclose(f0, expected, rtol=1e-12)
    assert outs["nom"].theta_norm == 0.0 and not outs["nom"].estimate.any()
    assert make_controller(cfg).name == cfg.control.controller.upper()


def test_the_controller_owns_its_reference_and_reset_restarts_it(cfg):
    ctrl = make_controller(cfg, "fs1")
    ref = JointReference.from_config(cfg)
    wrench = np.array([0.3, 0, 0, 0, 0, 0.01])

    def run():
        outs = []
        for t in (0.0, 0.9, 2.0, 3.99, 5.0):
            q, dq, _ = ref(t)
            out = ctrl.update(t, q + 1e-3, dq, wrench, 1e-3)
            np.testing.assert_allclose(out.qd, q, rtol=0, atol=1e-15)
            np.testing.assert_allclose(out.dqd, dq, rtol=0, atol=1e-15)
            outs.append(out)
        return outs

    first = run()
    assert first[-1].theta_norm > 0 and np.any(first[-1].lambda_c != np.array(ctrl.lambda_d))  # Θ, ∫ moved
    ctrl.reset()  # Θ = 0 and ∫ = 0 again: the same inputs give the same outputs, bit for bit
    for a, b in zip(first, run(), strict=True):
        assert a.tau.tolist() == b.tau.tolist() and a.theta_norm == b.theta_norm
        assert a.lambda_c.tolist() == b.lambda_c.tolist()


def test_force_integral_of_eq_11(cfg):
    """λc = λd − kλ ∫(λ − λd) dt, λ the multipliers of the measured wrench; λd from task.force_reference."""
    task = cfg.task.model_copy(update={"force_reference": (0.5, 0.02)})
    cfg2 = cfg.model_copy(update={"task": task})
    ctrl = make_controller(cfg2, "nom")
    con = ctrl.constraint
    lam_d = wrench_to_multipliers(np.array([0.5, 0, 0, 0, 0, 0.02]), con)
    wrench = np.array([1.5, 0.1, 0.0, 0.0, 0.0, 0.07])
    lam = wrench_to_multipliers(wrench, con)
    q, dq, _ = ctrl.reference(0.0)
    for _ in range(10):
        out = ctrl.update(0.0, q, dq, wrench, 2e-3)
    np.testing.assert_allclose(out.lam, lam, rtol=1e-14)
    np.testing.assert_allclose(out.lambda_c, lam_d - np.array(cfg.control.k_lambda) * (lam - lam_d) * 0.02,
                               rtol=1e-12)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("q", np.array([np.nan, 0.0, 0.0]), "non-finite input q=nan"),
        ("dq", np.array([0.0, np.inf, 0.0]), "non-finite input dq=inf"),
        ("wrench", np.array([0.0, 0, 0, 0, 0, np.nan]), "non-finite input wrench=nan"),
        ("dt", float("nan"), "non-finite input dt=nan"),
        ("dq", np.array([1e308, 1e308, 0.0]), "inputs too large to compute with (their sum is not finite)"),
        ("dt", 0.0, "dt must be > 0 s"),
        ("q", np.zeros(2), "expected q (3,)"),
        ("wrench", np.zeros(3), "wrench (6,)"),
    ],
)
def test_bad_input_raises_a_clear_error_not_a_nan_torque(cfg, field, value, message):
    ctrl = make_controller(cfg, "fs1")
    q, dq, _ = ctrl.reference(0.5)
    args = {"t": 0.5, "q": q, "dq": dq, "wrench": np.zeros(6), "dt": 1e-3, field: value}
    with pytest.raises(ControlError, match=message.replace("(", r"\(").replace(")", r"\)")):
        ctrl.update(**args)


def test_unknown_controller_names_the_choices(cfg):
    with pytest.raises(ValueError, match="unknown controller 'pid': expected one of nom, nn1, nn2, fs1, fs2"):
        make_controller(cfg, "pid")
