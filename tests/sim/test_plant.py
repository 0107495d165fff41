"""The true plant: held on the rule, consistent with the model, deterministic, and loud on bad input."""

import math

import numpy as np
import pytest

from rig.model.contact import multipliers_to_wrench
from rig.model.disturbance import Disturbance
from sim_backend.plant import ConstrainedPlant, PlantError

DT = 1e-3
STEPS = 4000  # the paper's 4 s at 1 kHz
FRICTIONLESS = {
    "plant.viscous_friction": [0.0, 0.0, 0.0],
    "plant.coulomb_friction": [0.0, 0.0, 0.0],
    "task.disturbance.enabled": False,
}


def _feed_forward(plant: ConstrainedPlant, t: float) -> np.ndarray:
    """The exact command for the reference at t: true M, C, G, friction, divided by the torque gain."""
    q, dq, ddq = plant.reference(t)
    return (plant.arm.inverse_dynamics(q, dq, ddq) + plant.friction_torque(dq)) / plant.torque_gain


def test_open_loop_inverse_dynamics_tracks_with_no_contact_force(cfg):
    plant = ConstrainedPlant(cfg, disturbance=False)
    con = plant.constraint
    err, lam, tau_rate, pinv = 0.0, 0.0, 0.0, 0.0
    prev = _feed_forward(plant, 0.0)
    for k in range(STEPS):
        tau = _feed_forward(plant, (k + 0.5) * DT)  # held over the period: sampled at its middle
        plant.step(tau, DT)
        s = plant.state
        err = max(err, abs(s.q[0] - plant.reference(s.t)[0][0]))
        lam = max(lam, float(np.abs(s.lam).max()))
        tau_rate = max(tau_rate, float(np.linalg.norm(tau - prev)) / DT)
        if k % 50 == 0:  # smooth in q: sampled every 50 ms is enough for a bound
            pinv = max(pinv, float(np.linalg.norm(np.linalg.pinv(con.jacobian(s.q).T), 2)))
        prev = tau
    assert err < 1e-3
    # the held command differs from the exact one at the step's end by ≈ ‖τ̇‖·dt/2; that residual goes
    # into λ through pinv(Jcᵀ): the bound (×1.5 for the tracking error) is ≈ 1e-3, against the 0.37 N
    # the disturbance puts there
    assert lam < 1.5 * tau_rate * DT / 2 * pinv


def _rule_residuals(cfg, q: np.ndarray, dq: np.ndarray) -> tuple[float, float, float, float]:
    """How far the reported q, dq are off the configured rule, by forward kinematics written out here
    (not the model's φ, which σ solves by construction): tip distance from the line y = βx + b through
    the trajectory's end points (m), link 3's angle to the line minus (π − alpha) (rad), the tip's speed
    across the line (m/s) and link 3's angular rate (rad/s)."""
    (x0, y0), (x1, y1) = cfg.task.trajectory.start, cfg.task.trajectory.end
    beta = (y1 - y0) / (x1 - x0)
    b = y0 - beta * x0
    lengths = np.array([link.length for link in cfg.arm.links])
    th, dth = np.cumsum(q), np.cumsum(dq)  # absolute link angles and their rates
    x, y = lengths @ np.cos(th), lengths @ np.sin(th)
    dx, dy = -(lengths * np.sin(th)) @ dth, (lengths * np.cos(th)) @ dth
    norm = math.hypot(1.0, beta)
    along = math.atan2(math.sin(th[2]) - beta * math.cos(th[2]), math.cos(th[2]) + beta * math.sin(th[2]))
    alpha = math.radians(cfg.task.constraint.alpha_deg)
    return (abs(y - beta * x - b) / norm, abs(math.remainder(along - (math.pi - alpha), 2 * math.pi)),
            abs(dy - beta * dx) / norm, abs(dth[2]))


def test_the_rule_holds_the_arm_exactly(cfg):
    assert cfg.task.constraint.beta is None and cfg.task.constraint.b is None  # the line of the end points
    plant = ConstrainedPlant(cfg)  # disturbance on, and a torque that pushes into the rule
    worst = np.zeros(4)
    for k in range(STEPS):
        push = plant.constraint.jacobian(plant.state.q).T @ np.array([0.5, 0.05])
        plant.step(_feed_forward(plant, (k + 0.5) * DT) + push, DT)
        worst = np.maximum(worst, _rule_residuals(cfg, plant.state.q, plant.state.dq))
    # Float64 rounding of the forward kinematics (terms <= 2 m, |dq| < 2 rad/s) is ~1e-15; σ's asin adds
    # eps/|cos u| with |cos u| > 0.5 on this path. 1e-12 is far above both and far below what a wrong
    # branch, line or L would give (mm, mrad), and below one encoder count at the tip (~4e-5 m).
    assert worst.max() < 1e-12, worst
    assert plant.state.t == pytest.approx(4.0, abs=1e-12)


def test_kinetic_energy_is_conserved_without_torque_and_friction(make_cfg):
    # RK4 at 1 ms: the relative energy error per step is ~ (h/τ)⁵ with τ ~ 1 s here, ≪ 1e-6 over 4 s
    plant = ConstrainedPlant(make_cfg(FRICTIONLESS))
    plant.reset(q1=0.1, dq1=0.15)
    e0 = plant.kinetic_energy()
    worst = 0.0
    for _ in range(STEPS):
        plant.step(np.zeros(3), DT)
        worst = max(worst, abs(plant.kinetic_energy() - e0) / e0)
    assert abs(plant.state.q[0] - 0.1) > 0.3  # it did move along the rule
    assert worst < 1e-6


def test_total_energy_is_conserved_in_a_vertical_plane(make_cfg):
    # a slight tilt (0.05 m/s²): the arm coasts up the rule, stops and slides back, inside the reach
    plant = ConstrainedPlant(make_cfg({**FRICTIONLESS, "arm.gravity": [0.0, -0.05]}))
    plant.reset(q1=0.0, dq1=0.2)

    def energy() -> float:
        return plant.kinetic_energy() + plant.arm.potential_energy(plant.state.q)

    e0, scale = energy(), plant.kinetic_energy()
    for _ in range(STEPS):
        plant.step(np.zeros(3), DT)
        assert abs(energy() - e0) < 1e-6 * scale
    assert plant.state.dq[0] < 0.0  # it did turn back


def test_disturbance_acts_inside_the_plant_from_the_onset(cfg):
    on, off = ConstrainedPlant(cfg, disturbance=True), ConstrainedPlant(cfg, disturbance=False)
    dist = Disturbance.from_config(cfg)
    for k in range(2500):
        tau = _feed_forward(on, (k + 0.5) * DT)
        on.step(tau, DT)
        off.step(tau, DT)
        t = on.state.t
        if t < 0.999:
            assert np.array_equal(on.state.q, off.state.q)
    np.testing.assert_allclose(on.state.tau_d, dist(on.state.t), rtol=1e-12)
    assert abs(on.state.q[0] - off.state.q[0]) > 1e-3  # 0.1 N·m for 1.5 s moves the arm visibly
    assert not off.state.tau_d.any()


def test_a_torque_the_rule_can_take_moves_nothing(make_cfg):
    # τ = Jcᵀμ is normal to the motion: the arm stays put and the rule answers with λ = −μ
    plant = ConstrainedPlant(make_cfg({"task.disturbance.enabled": False}))
    q0 = plant.state.q.copy()
    mu = np.array([0.3, -0.02])
    tau = plant.constraint.jacobian(q0).T @ mu / plant.torque_gain
    for _ in range(100):
        plant.step(tau, DT)
    s = plant.state
    np.testing.assert_allclose(s.q, q0, atol=1e-12)
    np.testing.assert_allclose(s.lam, -mu, atol=1e-12)
    np.testing.assert_allclose(s.wrench, multipliers_to_wrench(-mu, plant.constraint), atol=1e-12)
    assert s.wrench[0] == pytest.approx(math.sqrt(1 + plant.constraint.beta**2) * 0.3, rel=1e-9)


def test_state_reports_the_applied_torque_and_consistent_derivatives(cfg):
    plant = ConstrainedPlant(cfg, disturbance=False)
    tau = np.array([0.02, -0.01, 0.005])
    plant.step(tau, DT)
    s = plant.state
    np.testing.assert_allclose(s.tau_applied, (1 + np.array(cfg.plant.torque_constant_error)) * tau)
    con = plant.constraint
    np.testing.assert_allclose(con.jacobian(s.q) @ s.dq, 0.0, atol=1e-15)
    jc = con.jacobian(s.q)
    np.testing.assert_allclose(jc @ s.ddq + con.jacobian_dot(s.q, s.dq) @ s.dq, 0.0, atol=1e-14)
    # eq. (1) holds with f = Jcᵀλ
    lhs = plant.arm.inverse_dynamics(s.q, s.dq, s.ddq)
    rhs = s.tau_applied + s.tau_d - plant.friction_torque(s.dq) + con.jacobian(s.q).T @ s.lam
    np.testing.assert_allclose(lhs, rhs, atol=1e-14)
    with pytest.raises(ValueError, match="read-only"):
        s.q[0] = 1.0


def test_same_commands_same_trajectory_bit_for_bit(cfg):
    runs = []
    for _ in range(2):
        plant = ConstrainedPlant(cfg)
        for k in range(1500):
            plant.step(_feed_forward(plant, k * DT) * 1.01, DT)
        runs.append((plant.state.q.copy(), plant.state.lam.copy()))
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])


def test_reset_starts_at_the_trajectory_start(cfg):
    plant = ConstrainedPlant(cfg)
    plant.step(np.array([0.1, 0.0, 0.0]), DT)
    plant.reset()
    np.testing.assert_allclose(plant.state.q, plant.reference(0.0)[0], atol=1e-15)
    assert plant.state.t == 0.0 and not plant.state.dq.any()
    with pytest.raises(PlantError, match="plant reset: q1 = 3.1"):
        plant.reset(q1=3.1)


def test_the_clock_can_be_set_and_the_disturbance_follows(cfg):
    # a braked arm: the rig resets the plant where it stopped and lets time go on
    plant = ConstrainedPlant(cfg)
    plant.reset(q1=0.2, t=1.8)
    assert plant.state.t == 1.8
    np.testing.assert_allclose(plant.state.tau_d, Disturbance.from_config(cfg)(1.8), rtol=1e-15)
    plant.t = 2.5
    np.testing.assert_allclose(plant.state.tau_d, Disturbance.from_config(cfg)(2.5), rtol=1e-15)
    plant.step(np.zeros(3), DT)
    assert plant.state.t == pytest.approx(2.501, abs=1e-15)


@pytest.mark.parametrize(
    ("tau", "dt", "match"),
    [
        (np.zeros(2), DT, r"plant step 1: tau must have shape \(3,\), got \(2,\)"),
        (np.array([0.0, np.nan, 0.0]), DT, "plant step 1: tau must be 3 finite"),
        (np.zeros(3), 0.0, "plant step 1: dt must be a finite time > 0 s"),
        (np.zeros(3), float("inf"), "dt must be"),
    ],
)
def test_bad_commands_are_named(cfg, tau, dt, match):
    with pytest.raises(PlantError, match=match):
        ConstrainedPlant(cfg).step(tau, dt)


def test_leaving_the_rule_names_the_step(make_cfg):
    plant = ConstrainedPlant(make_cfg(FRICTIONLESS))
    with pytest.raises(PlantError, match=r"plant step \d+ \(t = .* s\): q1 = .* outside the rule's reach"):
        for _ in range(20000):
            plant.step(np.array([2.0, 0.0, 0.0]), DT)
