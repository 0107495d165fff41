"""The compliant rule: eq. (1) with a spring-and-damper λ, the rigid plant as its limit, one interface."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rig.loading import load_config
from sim_backend.compliant import CompliantPlant
from sim_backend.plant import ConstrainedPlant, PlantError, PlantState, RulePlant
from sim_backend.simrig import SimRig

TIP_MASS, TIP_INERTIA = 1.0, 0.1  # kg, kg·m²: the order of the arm's effective mass and inertia at the tip


def _compliant(stiffness: float, *, zeta: float = 1.0, **plant: object):
    """The default config with a compliant rule: kθ = k / 1000 (m²), both damped at zeta of critical."""
    base = load_config()
    k_rot = stiffness / 1e3
    contact = base.plant.contact.model_copy(update={
        "kind": "compliant",
        "stiffness": stiffness,
        "damping": 2 * zeta * math.sqrt(stiffness * TIP_MASS),
        "rotational_stiffness": k_rot,
        "rotational_damping": 2 * zeta * math.sqrt(k_rot * TIP_INERTIA),
    })
    return base.model_copy(update={"plant": base.plant.model_copy(update={"contact": contact, **plant})})


def _smooth_torque(t: float) -> np.ndarray:
    return np.array([0.05 * math.sin(2 * math.pi * t), 0.03 * math.cos(3 * t), -0.02 * math.sin(5 * t)])


def _run(plant, steps: int) -> tuple[np.ndarray, np.ndarray]:
    q, lam = np.empty((steps, 3)), np.empty((steps, 2))
    for k in range(steps):
        s = plant.state
        q[k], lam[k] = s.q, s.lam
        plant.step(_smooth_torque(s.t), 1e-3)
    return q, lam


def test_equations_of_motion_are_eq1_with_the_spring_force():
    """At an arbitrary state off the line: M q̈ + C q̇ + G = τa + τd − friction + Jcᵀλ with λ = −Kφ − Dφ̇,
    checked with rig.model.dynamics's matrices and rig.model.constraint's φ and Jc (independent of the
    plant's float kernel). Tolerance: rounding of terms of order 1 N·m, 1e-10."""
    cfg = _compliant(1e5)
    plant = CompliantPlant(cfg)
    con, arm = plant.constraint, plant.arm
    q = con.full(0.3) + np.array([1e-4, -2e-4, 3e-4])  # off the line and off c
    dq = np.array([0.2, -0.1, 0.05])
    th = np.cumsum(q)
    plant._th, plant._w_th = tuple(th.tolist()), tuple(np.cumsum(dq).tolist())
    plant.step(np.zeros(3), 1e-3)  # sets a held torque; put the state back where we want it
    plant._th, plant._w_th = tuple(th.tolist()), tuple(np.cumsum(dq).tolist())
    plant._state = None
    s = plant.state
    np.testing.assert_allclose(s.q, q, atol=1e-15)
    c = cfg.plant.contact
    kappa2 = 1 + con.beta**2
    phi = con.phi(q)
    dphi = con.jacobian(q) @ dq
    lam = np.array([
        -(c.stiffness * phi[0] + c.damping * dphi[0]) / kappa2,
        -(c.rotational_stiffness * phi[1] + c.rotational_damping * dphi[1]),
    ])
    np.testing.assert_allclose(s.lam, lam, rtol=1e-12, atol=1e-12)
    lhs = arm.mass_matrix(q) @ s.ddq + arm.coriolis_matrix(q, dq) @ dq + arm.gravity_torque(q)
    rhs = s.tau_applied + s.tau_d - plant.friction_torque(dq) + con.jacobian(q).T @ s.lam
    np.testing.assert_allclose(lhs, rhs, atol=1e-10)


def test_converges_to_the_rigid_plant_as_the_stiffness_grows():
    """Under a smooth torque (no disturbance), q and λ approach the rigid plant's as k grows tenfold.

    After the first 0.1 s (the contact's start-up transient, critically damped, dies in a few 1/ω):
    the errors fall with every decade and at k = 1e7 N/m are below 2e-5 rad and 10 % of the peak λ.
    """
    steps = 600
    rigid = ConstrainedPlant(load_config(), disturbance=False)
    q_r, lam_r = _run(rigid, steps)
    dq_err, dlam_err = [], []
    for k in (1e4, 1e5, 1e6, 1e7):
        q_c, lam_c = _run(CompliantPlant(_compliant(k), disturbance=False), steps)
        dq_err.append(float(np.abs(q_c - q_r)[100:].max()))
        dlam_err.append(float((np.abs(lam_c - lam_r)[100:] / np.abs(lam_r).max(axis=0)).max()))
    assert all(b < a for a, b in zip(dq_err, dq_err[1:], strict=False)), dq_err
    assert all(b < a for a, b in zip(dlam_err, dlam_err[1:], strict=False)), dlam_err
    assert dq_err[-1] < 2e-5 and dlam_err[-1] < 0.1, (dq_err, dlam_err)


def test_state_has_the_rigid_plants_fields_and_the_wrench_of_its_lambda():
    """Same PlantState; the wrench is λ at the sensor in link 3's actual frame (c + φ2, here ~c)."""
    plant = CompliantPlant(_compliant(1e5))
    for _ in range(1500):  # into the disturbance
        plant.step(_smooth_torque(plant.t), 1e-3)
    s = plant.state
    assert isinstance(s, PlantState)
    assert [np.shape(v) for v in s[1:]] == [(3,), (3,), (3,), (2,), (6,), (3,), (3,)]
    th3 = float(np.sum(s.q))
    beta = plant.constraint.beta
    lam1, lam2 = s.lam
    expected = [lam1 * (beta * math.cos(th3) - math.sin(th3)), -lam1 * (beta * math.sin(th3) + math.cos(th3)),
                0.0, 0.0, 0.0, lam2]
    np.testing.assert_allclose(s.wrench, expected, rtol=1e-12, atol=1e-15)
    assert abs(plant.distance()) < 1e-3  # the tip stays within a millimetre of the rule at 1e5 N/m


def test_rig_selects_the_plant_by_config():
    assert isinstance(SimRig(load_config()).plant, RulePlant)  # ConstrainedPlant, or its compiled twin
    assert type(SimRig(_compliant(1e5)).plant) is CompliantPlant


def test_substeps_follow_the_stiffness():
    """h·(ω + γ) <= 0.5 per RK4 substep: a stiffer rule needs more of them, never fewer than configured."""
    soft, stiff = CompliantPlant(_compliant(1e4)), CompliantPlant(_compliant(1e7))
    assert soft.substeps == 1 < stiff.substeps
    assert CompliantPlant(_compliant(1e4, substeps=4)).substeps == 4


def test_bad_torque_is_a_clear_error():
    plant = CompliantPlant(_compliant(1e5))
    with pytest.raises(PlantError, match=r"plant step 1: tau must be 3 finite N·m"):
        plant.step(np.array([0.0, math.nan, 0.0]), 1e-3)
    with pytest.raises(PlantError, match=r"plant step 1: dt must be a finite time > 0 s"):
        plant.step(np.zeros(3), 0.0)


@pytest.mark.parametrize("kind", ["rigid", "compliant"])
def test_true_lambda_and_wrench_agree_through_the_sensor_map(kind):
    """The truth a run logs beside the sensor (λ and the wrench of PlantState): the controller's map
    wrench → λ (rig.model.contact) gives back the plant's λ, for both contacts, under the disturbance.
    Tolerance: rounding, and for the compliant rule the sensor frame's tilt by φ2 (|φ2| < 1e-4 rad here),
    which turns a λ1 of ~1 N by < 1e-4 relative."""
    from rig.model.contact import multipliers_to_wrench, wrench_to_multipliers

    cfg = load_config() if kind == "rigid" else _compliant(1e6)
    plant = ConstrainedPlant(cfg) if kind == "rigid" else CompliantPlant(cfg)
    worst = 0.0
    for _ in range(2500):
        plant.step(_smooth_torque(plant.t), 1e-3)
        s = plant.state
        back = wrench_to_multipliers(s.wrench, plant.constraint)
        worst = max(worst, float(np.abs(back - s.lam).max() / max(1.0, np.abs(s.lam).max())))
        if kind == "rigid":
            np.testing.assert_array_equal(s.wrench, multipliers_to_wrench(s.lam, plant.constraint))
    assert worst < (1e-12 if kind == "rigid" else 1e-4), worst
