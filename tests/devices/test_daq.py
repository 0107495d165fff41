"""DAQ counts -> differential forces -> wrench (eqs. 15-26 or a calibration), and saturation -> invalid."""

import math

import numpy as np
import pytest

from rig.devices.calibration import Calibration, CalibrationError, load_calibration
from rig.devices.daq import ForceSensorDaq
from rig.loading import load_config

# configs/uarm.yaml: 16-bit ADC over ±10 V, INA gain 4000, cells 1.36e-4 V/N, d1 = d2 = 0.04 m.
K = (10.0 / 2**15) / (4000.0 * 1.36e-4)  # N per count
D = 0.04
S3 = math.sqrt(3.0)


def sensor(**update):
    return load_config().sensor.model_copy(update=update)


def test_counts_to_wrench_by_hand():
    daq = ForceSensorDaq(sensor())
    r = daq.convert([1000, 2000, -500, 300, -100, 400], [0] * 6)
    f1, f2, f3, f4, f5, f6 = np.array([1000, 2000, -500, 300, -100, 400]) * K
    np.testing.assert_allclose(r.forces, [f1, f2, f3, f4, f5, f6], rtol=1e-12)
    expected = [
        f1 + f2 + f3,  # eq. (18)
        (f5 - f4 - (f4 - f6)) / 2,  # eq. (24)
        S3 * (f5 - f6) / 2,  # eq. (25)
        -D * (f4 + f5 + f6) / (2 * S3),  # eq. (26)
        D * (2 * f1 - f2 - f3) / (2 * S3),  # eq. (19)
        D * (f3 - f2) / 2,  # eq. (20)
    ]
    np.testing.assert_allclose(r.wrench, expected, rtol=1e-12, atol=1e-15)
    assert r.valid and not r.saturated.any()


def test_zero_offsets_are_subtracted_after_scaling():
    daq = ForceSensorDaq(sensor(zero_offsets=(0.5, 0.0, 0.0, 0.0, 0.0, -0.25)))
    r = daq.convert([0] * 6)
    np.testing.assert_allclose(r.forces, [-0.5, 0, 0, 0, 0, 0.25])
    assert r.wrench[0] == pytest.approx(-0.5)  # Fx = F1 + F2 + F3


@pytest.mark.parametrize("channel,count", [(0, 32767), (4, -32768)])
def test_a_count_at_the_adc_limit_makes_every_output_invalid(channel, count):
    counts = [10] * 6
    counts[channel] = count
    r = ForceSensorDaq(sensor()).convert(counts, [0] * 6)
    assert r.saturated.tolist() == [i == channel for i in range(6)]
    assert not r.valid


def test_the_nodes_own_saturation_flag_counts_too():
    r = ForceSensorDaq(sensor()).convert([10] * 6, [0, 0, 0, 1, 0, 0])
    assert r.saturated.tolist() == [False, False, False, True, False, False]
    assert not r.valid


def test_reading_is_immutable():
    r = ForceSensorDaq(sensor()).convert([1] * 6)
    with pytest.raises(ValueError):
        r.wrench[0] = 1.0


def write(tmp_path, text):
    p = tmp_path / "cal.yaml"
    p.write_text(text)
    return p


def test_calibration_matrix_and_bias_replace_the_nominal_equations(tmp_path):
    m = np.arange(36, dtype=float).reshape(6, 6) + 10 * np.eye(6)
    rows = "\n".join(f"  - {list(map(float, row))}" for row in m)
    p = write(tmp_path, f"matrix:\n{rows}\nbias: [1, 2, 3, 4, 5, 6]\nnote: bench, 2024\n")
    daq = ForceSensorDaq(sensor(calibration=str(p)))
    counts = np.array([100, -200, 300, 0, 50, -50])
    r = daq.convert(counts)
    np.testing.assert_allclose(r.wrench, m @ (counts * K) + [1, 2, 3, 4, 5, 6], rtol=1e-12)


@pytest.mark.parametrize(
    "text,message",
    [
        (
            "matrix: [[1,0,0,0,0,0]]\nbias: [0,0,0,0,0,0]\n",
            r"matrix: expected 6 rows of 6 numbers, got 1 rows",
        ),
        (
            "matrix: " + str([[1.0] * 6] * 5 + [[1.0] * 5]) + "\nbias: [0,0,0,0,0,0]\n",
            r"matrix\[5\]: .*got 5",
        ),
        ("matrix: " + str(np.eye(6).tolist()) + "\nbias: [0,0,0,0,0,x]\n", r"bias\[5\]: expected a finite"),
        ("matrix: " + str(np.eye(6).tolist()) + "\n", r"missing key 'bias'"),
        ("matrix: " + str(np.eye(6).tolist()) + "\nbias: [0,0,0,0,0,0]\ngain: 2\n", r"unknown key.*gain"),
        ("matrix: " + str(np.zeros((6, 6)).tolist()) + "\nbias: [0,0,0,0,0,0]\n", r"singular"),
        ("- 1\n- 2\n", r"expected a mapping"),
    ],
)
def test_a_bad_calibration_file_names_the_file_and_key(tmp_path, text, message):
    p = write(tmp_path, text)
    with pytest.raises(CalibrationError, match=message) as info:
        load_calibration(p)
    assert str(p) in str(info.value)


def test_a_missing_calibration_file_is_a_clear_error(tmp_path):
    with pytest.raises(CalibrationError, match=r"cannot read sensor calibration .*nope\.yaml"):
        ForceSensorDaq(sensor(calibration=str(tmp_path / "nope.yaml")))


def test_the_wrench_sums_each_row_in_index_order_with_the_bias_last():
    """One fixed order, the one rig/csrc/hal.c uses: bit for bit ((m0 f0 + m1 f1) + ...) + m5 f5, then + b.
    numpy's `@` (BLAS: SIMD blocks, fused multiply-adds) gives another order, so it may differ, but only
    in rounding: by at most 6 roundings of the largest term, 6 * eps * sum_j |m_ij f_j|."""
    rng = np.random.default_rng(3)
    m = rng.normal(size=(6, 6))
    bias = rng.normal(size=6)
    daq = ForceSensorDaq(sensor(), calibration=Calibration(m, bias, "test"))
    for _ in range(300):
        counts = rng.integers(-32767, 32767, size=6)
        r = daq.convert(counts)
        f = r.forces.tolist()
        expected = []
        for i in range(6):
            w = m[i, 0] * f[0]
            for j in range(1, 6):
                w = w + m[i, j] * f[j]
            expected.append(w + bias[i])
        assert r.wrench.tolist() == expected
        blas = m @ r.forces + bias
        bound = 6 * np.finfo(float).eps * (np.abs(m) @ np.abs(r.forces) + np.abs(bias))
        assert np.all(np.abs(blas - r.wrench) <= bound)
