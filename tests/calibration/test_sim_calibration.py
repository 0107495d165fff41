"""`rig calibrate` against the simulated rig whose sensor is not the nominal one (plant.sensor.truth).

The simulated fixture is the operator: it hangs each step's load (which swings, then settles) when the
session asks. The calibration must recover the true map to within what the noise allows, and a wrench
measured through the written file must beat the nominal equations.
"""

import uuid

import numpy as np
import pytest
import yaml

from rig.calibration.checks import fit_loads, full_scale
from rig.calibration.fit import gram_inverse, propagate_std
from rig.calibration.plan import load_plan
from rig.cli import main
from rig.clock import LockstepClock
from rig.devices.calibration import load_calibration
from rig.hal import Rig
from rig.loading import config_from_dict, load_config
from rig.sensor.channels import ChannelScale
from rig.sensor.equations import nominal_matrix
from rig.transport import CanTransport

virtual = pytest.importorskip("sim_backend.attach.virtual")
from sim_backend.fixture import Fixture  # noqa: E402
from sim_backend.sensor_truth import true_forward  # noqa: E402

GAINS = [0.03, -0.02, 0.025, -0.03, 0.015, -0.01]
CROSSTALK = np.zeros((6, 6))
CROSSTALK[0, 1], CROSSTALK[1, 2], CROSSTALK[2, 0] = 0.02, -0.015, 0.01  # neighbours in triangle d1
CROSSTALK[3, 4], CROSSTALK[4, 5], CROSSTALK[5, 3] = -0.02, 0.01, 0.015  # and in triangle d2
CROSSTALK[0, 3], CROSSTALK[4, 1] = 0.01, -0.01  # and across them
CAPTURE = ["--samples", "100", "--tare-samples", "300"]  # M and the tare's N: the bound scales as 1/sqrt


def imperfect_config(path):
    data = load_config().model_dump(mode="json")
    data["bus"]["can"]["channel"] = f"cal-{uuid.uuid4().hex}"  # a virtual bus of its own
    data["plant"]["sensor"]["truth"] = {"gain_errors": GAINS, "crosstalk": CROSSTALK.tolist()}
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return config_from_dict(data, str(path))


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory):
    """Run `rig calibrate --backend sim` once; return (config, its path, the plan, calibration path)."""
    tmp = tmp_path_factory.mktemp("cal")
    cfg = imperfect_config(tmp / "rig.yaml")
    plan_path = "configs/loadplans/uarm-basic.yaml"
    out = tmp / "sensor.yaml"
    rc = main(["calibrate", "--backend", "sim", "--config", str(tmp / "rig.yaml"), "--plan", plan_path,
               "--out", str(out), "--no-plot", "--seed", "5", *CAPTURE])
    assert rc == 0
    plan = load_plan(plan_path).with_capture(samples=100, tare_samples=300)
    return cfg, plan, out


def test_calibration_recovers_the_true_sensor_within_the_noise_bound(calibrated):
    cfg, plan, out = calibrated
    s = cfg.sensor
    a_true = true_forward(s, cfg.plant.sensor.truth)
    c_true = np.linalg.inv(a_true)
    with virtual.virtual_sim(cfg, seed=5) as sim:  # the same seed draws the same cell offsets
        offsets = sim.rig.daq.chain.offsets
    b_true = -c_true @ (offsets[0] - offsets[1])  # F = F_A - F_B: each pair's offsets differ
    # The bound. Each channel is the difference of two cells with white noise sigma = noise_std and one
    # ADC rounding: sigma_F^2 = 2 noise_std^2 + lsb^2 / 12 (0.00707 N). The fit's parameters then have
    # covariance sigma_F^2 (X^T X)^-1 over the design X = [W, 1] of the tare (300 samples) and the 36 fit
    # steps (100 samples each); propagated to C = inv(A), b = -C f0 (rig.calibration.fit) that gives each
    # element's standard uncertainty. The swing of a hung load (5 %, tau = 20 ms) has decayed by e^-5 or
    # more before capture starts, ~1e-3 of sigma_F/sqrt(M) per step: it does not enter the bound.
    lsb = ChannelScale.from_config(s).newton_per_count
    sigma_f2 = 2 * cfg.plant.sensor.noise_std**2 + lsb**2 / 12
    loads, steps = fit_loads(plan)
    design = np.repeat(loads, [plan.capture.tare_samples] + [plan.capture.samples] * len(steps), axis=0)
    std_c, std_b = propagate_std(c_true, b_true, gram_inverse(design, full_scale(s)), np.full(6, sigma_f2))
    cal = load_calibration(out)
    z_c = np.abs(cal.matrix - c_true) / std_c
    z_b = np.abs(cal.bias - b_true) / std_b
    # 5 sigma per parameter: P(|z| > 5) = 5.7e-7, so 42 parameters fail by chance with P ~ 2e-5
    assert z_c.max() < 5 and z_b.max() < 5, (z_c.max(), z_b.max())
    # and the bound is tight enough to matter: the nominal matrix lies far outside it
    assert (np.abs(nominal_matrix(s.d1, s.d2) - c_true) / std_c).max() > 100
    doc = yaml.safe_load(out.read_text())
    assert doc["quality"]["validation"]["method"] == "held-out steps"
    assert abs(doc["quality"]["nominal"]["gain_error_pct"]["Fx"]) > 1  # it saw the 3 % gain error


def test_a_wrench_measured_with_the_calibration_beats_the_nominal_equations(calibrated, tmp_path):
    cfg, _, out = calibrated
    cfg = cfg.model_copy(update={"sensor": cfg.sensor.model_copy(update={"calibration": str(out)})})
    fs = full_scale(cfg.sensor)
    nominal = nominal_matrix(cfg.sensor.d1, cfg.sensor.d2)
    # loads the plan never used, every axis at once, 5-25 % of full scale
    rng = np.random.default_rng(11)
    loads = rng.uniform(0.05, 0.25, (4, 6)) * rng.choice([-1, 1], (4, 6)) * fs
    m = 200
    err_cal, err_nom = [], []
    with virtual.virtual_sim(cfg, seed=5) as sim:
        fixture = Fixture(sim, swing=0.0)
        with Rig(cfg, CanTransport.open(cfg.bus.can), clock=LockstepClock(cfg.timing)) as rig:
            rig.configure()
            rig.activate()
            for w in loads:
                fixture.apply(w)
                cal, nom = [], []
                for _ in range(m + 2):  # the sample of the SYNC that applied the load comes one cycle late
                    state = rig.cycle()
                    rig.write(np.zeros(cfg.n_joints))
                    cal.append(state.wrench)  # through the DAQ device and the calibration file
                    nom.append(nominal @ state.forces)  # eqs. (15)-(26)
                err_cal.append(np.mean(cal[2:], axis=0) - w)
                err_nom.append(np.mean(nom[2:], axis=0) - w)
    err_cal, err_nom = np.abs(err_cal) / fs, np.abs(err_nom) / fs
    # calibrated: the mean of 200 readings is off by noise/sqrt(200) (1/14 of one reading's) plus the fit's
    # own error (of the same order, see the first test): both well under one reading's U95 in the report
    u95 = np.array(list(yaml.safe_load(out.read_text())["quality"]["validation"]["u95_pct_fs"].values()))
    assert (err_cal * 100 < u95).all(), err_cal * 100 / u95
    # nominal: the 1-3 % gain errors and cross-talk of the true sensor, on loads of 5-25 % FS
    assert err_nom.max() > 20 * err_cal.max()
    assert np.linalg.norm(err_cal) < 0.05 * np.linalg.norm(err_nom)
