"""Equations (15)-(26) and the channel scaling, against hand-computed values and Table 1."""

import math

import numpy as np
import pytest

from rig.loading import load_config
from rig.sensor.channels import ChannelScale
from rig.sensor.equations import axis_ranges, nominal_matrix


def test_hand_computed_wrench():
    d1, d2 = 0.04, 0.05
    f = np.array([1.0, 2.0, 4.0, 3.0, 5.0, -1.0])
    w = nominal_matrix(d1, d2) @ f
    s3 = math.sqrt(3)
    expected = [
        1 + 2 + 4,  # (18)
        (5 - 3 - (3 - -1)) / 2,  # (24)
        s3 * (5 - -1) / 2,  # (25)
        -d2 * (3 + 5 - 1) / (2 * s3),  # (26)
        d1 * (1 - 2 - (4 - 1)) / (2 * s3),  # (19)
        d1 * (4 - 2) / 2,  # (20)
    ]
    np.testing.assert_allclose(w, expected, rtol=1e-15, atol=1e-15)


def test_table_1_ranges():
    # Table 1: Fx 44.1, Fy 29.4, Fz 25.5 N; Mx 12.7 d2, My 17 d1, Mz 14.7 d1 (printed to 3 figures).
    d1, d2 = 0.04, 0.05
    r = axis_ranges(d1, d2, 14.7)
    np.testing.assert_allclose(r, [44.1, 29.4, 25.5, 12.7 * d2, 17.0 * d1, 14.7 * d1], rtol=5e-3)


def test_matrix_is_invertible_for_the_simulated_daq():
    n = nominal_matrix(0.04, 0.04)
    assert np.linalg.cond(n) < 1e3


def test_channel_round_trip_within_half_a_count_and_saturation():
    scale = ChannelScale.from_config(load_config().sensor)
    # 16 bits over +-10 V, INA 4000, 0.136 mV/N: 14.7 N is 8 V, well inside the ADC.
    assert scale.newton_per_count == pytest.approx(10.0 / 32768 / (4000 * 1.36e-4))
    forces = np.array([-14.7, -1.0, 0.0, 0.001, 3.3, 14.7])
    counts, sat = scale.to_counts(forces)
    assert not sat.any()
    np.testing.assert_array_less(np.abs(scale.to_force(counts) - forces), scale.newton_per_count / 2 + 1e-12)
    counts, sat = scale.to_counts(np.array([100.0, -100.0, 0.0]))
    assert sat.tolist() == [True, True, False]
    assert counts.tolist() == [scale.max_count, scale.min_count, 0]
