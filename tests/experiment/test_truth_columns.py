"""The record's truth columns (simulation): the plant's own λ and wrench beside what the sensor chain
measured, so E[λ] and the DAQ can be checked against truth."""

from __future__ import annotations

import numpy as np

from rig.experiment.runner import run_experiment
from rig.loading import load_config
from rig.model.constraint import LineConstraint
from rig.model.contact import wrench_components
from rig.runlog import RunFolder, read_samples
from rig.sensor.channels import ChannelScale
from rig.sensor.equations import nominal_matrix

WRENCH = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")


def test_the_measured_wrench_equals_the_true_one_within_the_adc_rounding(tmp_path):
    cfg = load_config()
    ideal = cfg.plant.sensor.model_copy(update={"noise_std": 0.0, "offset_std": 0.0})  # quantisation only
    # A noiseless DAQ holds its codes, which the stuck-channel check would rightly trip on: off here.
    cfg = cfg.model_copy(update={"plant": cfg.plant.model_copy(update={"sensor": ideal}),
                                 "safety": cfg.safety.model_copy(update={"frozen_cycles": None})})
    result = run_experiment(cfg, controller="nom", out=tmp_path, duration=0.5)
    assert result.stop.ok, result.stop.line()
    cols = read_samples(result.folder / RunFolder.SAMPLES)
    true = np.column_stack([cols[f"{a}_true"] for a in WRENCH])
    measured = np.column_stack([cols[a] for a in WRENCH])
    # The record holds the truth after SYNC k's step, which is what the DAQ sampled for cycle k.
    lsb = ChannelScale.from_config(cfg.sensor).newton_per_count
    # Each channel is rounded to an ADC code once, so axis i is off by at most sum_j |N_ij| * lsb / 2.
    tol = np.abs(nominal_matrix(cfg.sensor.d1, cfg.sensor.d2)).sum(axis=1) * lsb / 2 + 1e-12
    assert np.all(np.abs(measured - true) <= tol), np.abs(measured - true).max(axis=0)
    assert np.abs(true[:, 0]).max() > 100 * lsb  # the rule pushed back: not a check of zeros
    # ... and the true multipliers map to the true wrench by the contact map the controller inverts
    lam = np.column_stack([cols["lambda_true1"], cols["lambda_true2"]])
    rule = LineConstraint.from_config(cfg)
    mapped = np.array([wrench_components(a, b, rule) for a, b in lam.tolist()])
    np.testing.assert_allclose(mapped, true, rtol=1e-12, atol=1e-15)  # the same float expressions

