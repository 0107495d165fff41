"""The DAQ node: the plant's wrench back through eqs. (15)-(26), with cell noise, offsets and saturation."""

import numpy as np
import pytest

from rig.config import ConfigError
from rig.sensor.channels import ChannelScale
from rig.sensor.equations import nominal_matrix
from sim_backend.errors import SimError
from sim_backend.nodes.daq import LoadCellChain


def daq_counts(frames):
    a = next(f for f in frames if type(f).__name__ == "DAQ_A")
    b = next(f for f in frames if type(f).__name__ == "DAQ_B")
    counts = np.array([a.ch_1, a.ch_2, a.ch_3, b.ch_4, b.ch_5, b.ch_6])
    sat = np.array([a.sat_1, a.sat_2, a.sat_3, b.sat_4, b.sat_5, b.sat_6])
    return counts, sat


def test_without_noise_the_counts_give_back_the_plants_wrench_to_the_adc_resolution(host, make_cfg):
    cfg = make_cfg({"plant.sensor.noise_std": 0.0, "plant.sensor.offset_std": 0.0})
    h = host(config=cfg)
    h.activate()
    scale = ChannelScale.from_config(cfg.sensor)
    n = nominal_matrix(cfg.sensor.d1, cfg.sensor.d2)
    # Rounding to the nearest code errs by half a count per channel; through N that is at most
    # 0.5 lsb times the row's absolute sum, per wrench axis.
    bound = 0.5 * scale.newton_per_count * np.abs(n).sum(axis=1)
    worst = 0.0
    for _ in range(200):
        out = h.cycle([0.3, 0.2, -0.2])  # presses the end-effector against the rule: Fx and Mz != 0
        counts, sat = daq_counts(out)
        wrench = n @ scale.to_force(counts)  # the host's conversion, eqs. (15)-(26)
        truth = h.rig.plant.state.wrench
        assert not sat.any()
        assert np.all(np.abs(wrench - truth) <= bound + 1e-12)
        worst = max(worst, abs(truth[0]))
    assert worst > 1.0  # the test is about a real force, not about zeros


def test_noise_and_offsets_have_the_configured_size(make_cfg):
    sigma, spread = 0.01, 0.05
    cfg = make_cfg({"plant.sensor.noise_std": sigma, "plant.sensor.offset_std": spread})
    chain = LoadCellChain(cfg.sensor, cfg.plant.sensor, np.random.default_rng(3))
    scale = ChannelScale.from_config(cfg.sensor)
    samples = np.array([scale.to_force(chain.sample(np.zeros(6))[0]) for _ in range(4000)])
    bias = chain.offsets[0] - chain.offsets[1]  # F_A - F_B at zero load
    # The mean of 4000 samples of sd sqrt(2)·sigma errs by 5 sd / sqrt(4000) at most, plus half an lsb.
    tol = 5 * np.sqrt(2) * sigma / np.sqrt(4000) + 0.5 * scale.newton_per_count
    np.testing.assert_allclose(samples.mean(axis=0), bias, atol=tol)
    # The sd of a differential channel is sqrt(2)·sigma (two independent cells); 4000 samples: within 10 %.
    np.testing.assert_allclose(samples.std(axis=0), np.sqrt(2) * sigma, rtol=0.10)
    assert np.abs(chain.offsets).max() > 0.0


def test_an_overloaded_cell_flags_its_channel_only(make_cfg):
    cfg = make_cfg({"plant.sensor.noise_std": 0.0, "plant.sensor.offset_std": 0.0})
    chain = LoadCellChain(cfg.sensor, cfg.plant.sensor, np.random.default_rng(0))
    n = nominal_matrix(cfg.sensor.d1, cfg.sensor.d2)
    forces = np.array([16.0, 1.0, -2.0, 0.5, -14.0, 3.0])  # pair 1 beyond the cells' ±14.7 N
    counts, sat = chain.sample(n @ forces)
    assert sat.tolist() == [True, False, False, False, False, False]


def test_the_adc_rail_flags_a_channel(make_cfg):
    # With 10x the INA gain a 3 N differential already needs 16 V: the ADC clips at ±10 V.
    quiet = {"plant.sensor.noise_std": 0.0, "plant.sensor.offset_std": 0.0}
    cfg = make_cfg({"sensor.ina_gain": 40000.0, **quiet})
    chain = LoadCellChain(cfg.sensor, cfg.plant.sensor, np.random.default_rng(0))
    n = nominal_matrix(cfg.sensor.d1, cfg.sensor.d2)
    counts, sat = chain.sample(n @ np.array([0.0, 0.0, 3.0, 0.0, 0.0, -3.0]))
    assert sat.tolist() == [False, False, True, False, False, True]
    scale = ChannelScale.from_config(cfg.sensor)
    assert counts[2] == scale.max_count and counts[5] == scale.min_count


def test_a_preload_outside_the_cells_range_is_refused(make_cfg, cfg):
    with pytest.raises(ConfigError, match="plant.sensor.preload: 20.0 N is beyond sensor.cell_range"):
        make_cfg({"plant.sensor.preload": 20.0})  # at load
    sim = cfg.plant.sensor.model_copy(update={"preload": 20.0})  # and by the node, given one in code
    with pytest.raises(SimError, match="plant.sensor.preload"):
        LoadCellChain(cfg.sensor, sim, np.random.default_rng(0))
