"""plant.sensor.truth: the default changes nothing; gains and cross-talk reach the DAQ's channels."""

import numpy as np
import pytest

from rig.config import ConfigError
from rig.loading import config_from_dict, load_config
from rig.sensor.equations import nominal_matrix
from sim_backend.nodes.daq import LoadCellChain
from sim_backend.sensor_truth import true_forward


def with_truth(truth):
    data = load_config().model_dump(mode="json")
    data["plant"]["sensor"]["truth"] = truth
    data["plant"]["sensor"]["noise_std"] = 0.0
    data["plant"]["sensor"]["offset_std"] = 0.0
    return config_from_dict(data, "test config")


def test_default_truth_is_the_nominal_sensor_bit_for_bit():
    cfg = load_config()
    inverse = np.linalg.inv(nominal_matrix(cfg.sensor.d1, cfg.sensor.d2))
    assert np.array_equal(true_forward(cfg.sensor, cfg.plant.sensor.truth), inverse)


def test_gains_and_crosstalk_reach_the_channels():
    x = np.zeros((6, 6))
    x[1, 0] = 0.05  # channel F2 also reads 5 % of F1's force
    cfg = with_truth({"gain_errors": [0.1, 0, 0, 0, 0, -1.0], "crosstalk": x.tolist()})
    chain = LoadCellChain(cfg.sensor, cfg.plant.sensor, np.random.default_rng(0))
    w = np.array([3.0, 0, 0, 0, 0.05, 0.0])  # Fx and My: pairs 1-3 only
    f = np.linalg.inv(nominal_matrix(cfg.sensor.d1, cfg.sensor.d2)) @ w
    got = chain.differential_forces(w)
    assert got[0] == pytest.approx(1.1 * f[0])
    assert got[1] == pytest.approx(f[1] + 0.05 * f[0])
    assert got[5] == pytest.approx(0.0)  # a gain error of -1: a dead channel


def test_a_channel_gain_in_the_crosstalk_matrix_is_refused_with_its_key_path():
    x = np.zeros((6, 6))
    x[2, 2] = 0.1
    with pytest.raises(ConfigError, match=r"plant\.sensor\.truth: crosstalk\[2\]\[2\] is 0.1: .*gain_errors"):
        with_truth({"crosstalk": x.tolist()})
    with pytest.raises(ConfigError, match=r"plant\.sensor\.truth\.gain_errors"):
        with_truth({"gain_errors": [0.0] * 5})
