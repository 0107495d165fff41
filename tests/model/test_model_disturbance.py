"""τd of Section 7.1 with the config's reading (0.1 N·m, centre 2 s, width 1/3 s, onset 1 s)."""

import math

import numpy as np
import pytest

from rig.loading import load_config
from rig.model.disturbance import Disturbance


@pytest.fixture(scope="module")
def dist():
    return Disturbance.from_config(load_config())


def test_zero_before_the_onset(dist):
    assert all(not dist(t).any() for t in np.linspace(0.0, 0.999, 200))
    assert dist(1.0).any()


def test_peaks_near_0_1_nm_near_2_s(dist):
    t = np.arange(1.0, 4.0, 1e-4)
    tau = np.array([dist(ti) for ti in t])
    cfg = load_config().task.disturbance
    for j, f in enumerate(cfg.frequencies_hz):
        k = int(np.argmax(np.abs(tau[:, j])))
        # the sinusoid's crest nearest 2 s is at most a quarter period away; the window there is > 0.96
        assert 0.096 <= abs(tau[k, j]) <= 0.1
        assert abs(t[k] - 2.0) <= 0.25 / f + 1e-3


def test_formula_at_one_instant(dist):
    t = 2.3
    env = math.exp(-(0.3**2) / (2 * (1 / 3) ** 2))
    expected = [0.1 * env * math.sin(3.6 * math.pi * t), -0.1 * env * math.sin(2.7 * math.pi * t),
                0.1 * env * math.sin(1.8 * math.pi * t)]
    np.testing.assert_allclose(dist(t), expected, rtol=1e-9)


def test_disabled_is_zero():
    d = Disturbance.from_config(load_config(), enabled=False)
    assert not d(2.0).any()
