"""Synthetic sensors for the calibration tests: a known channel map F = A W + f0 plus white noise."""

from pathlib import Path

import numpy as np
import pytest

from rig.calibration.plan import load_plan
from rig.calibration.recording import RecordingWriter, StepData
from rig.loading import load_config
from rig.sensor.channels import ChannelScale
from rig.sensor.equations import nominal_matrix

PLAN = Path(__file__).resolve().parents[2] / "configs" / "loadplans" / "uarm-basic.yaml"


@pytest.fixture
def sensor():
    return load_config().sensor


@pytest.fixture
def plan():
    return load_plan(PLAN)


@pytest.fixture
def true_map(sensor):
    """(A, f0) of a sensor off nominal: inv(N) with +-3 % gains, +-2 % cross-talk, offsets of ~0.05 N."""
    rng = np.random.default_rng(1)
    mix = np.diag(1 + rng.uniform(-0.03, 0.03, 6)) + 0.02 * rng.uniform(-1, 1, (6, 6)) * (1 - np.eye(6))
    return mix @ np.linalg.inv(nominal_matrix(sensor.d1, sensor.d2)), rng.normal(0, 0.05, 6)


def step_counts(sensor, wrench, m, forward, offset, noise, rng):
    """m samples of counts for one load, as a DAQ would report them (zero_offsets added back)."""
    scale = ChannelScale.from_config(sensor)
    f = forward @ wrench + offset + rng.normal(0, noise, (m, 6))
    counts, sat = scale.to_counts(f + np.asarray(sensor.zero_offsets))
    return StepData(counts, sat)


@pytest.fixture
def synth(tmp_path):
    """synth(plan, sensor, forward, offset, noise, seed) -> path of a recording made on that sensor."""

    def make(plan, sensor, forward, offset, noise, seed=0, name="rec.csv", samples=None):
        rng = np.random.default_rng(seed)
        path = tmp_path / name
        with RecordingWriter(path, plan) as out:
            tare = plan.capture.tare_samples
            out.step(0, step_counts(sensor, np.zeros(6), tare, forward, offset, noise, rng))
            for s in plan.steps:
                out.step(s.number, step_counts(sensor, s.wrench, samples or plan.capture.samples, forward,
                                               offset, noise, rng))
        return path

    return make
