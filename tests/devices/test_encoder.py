"""Encoder counts -> angle, and unwrapping a 24-bit wire count across its rollover."""

import math

import pytest

from rig.devices.encoder import EncoderScale, Unwrapper
from rig.loading import load_config


def test_scale_matches_counts_per_joint_rev():
    enc = load_config().joints[0].encoder
    scale = EncoderScale.from_config(enc)
    assert scale.to_angle(98304) == pytest.approx(2 * math.pi, rel=1e-15)
    q = 0.6578
    c = scale.to_counts(q)
    # A decoder counts whole edges: the angle it reports is at most one count below the truth.
    assert 0 <= q - scale.to_angle(c) < scale.rad_per_count


def test_sign_and_offset():
    enc = load_config().joints[0].encoder.model_copy(update={"sign": -1, "zero_offset_deg": 90.0})
    scale = EncoderScale.from_config(enc)
    assert scale.to_angle(0) == pytest.approx(math.pi / 2)
    assert scale.to_angle(98304 // 4) == pytest.approx(0.0, abs=1e-12)
    assert scale.to_counts(scale.to_angle(-1234)) == -1234


def test_unwrap_across_rollover_both_ways():
    u = Unwrapper(24)
    mod = 1 << 24
    assert u.update(mod - 3) == -3  # the first sample is read as two's complement
    assert u.update(2) == 2  # crossed zero upwards
    seq = [(mod // 2 - 10 + k * 7) % mod for k in range(5)]
    u.reset()
    values = [u.update(s) for s in seq]
    assert [b - a for a, b in zip(values, values[1:], strict=False)] == [7, 7, 7, 7]
    # A wide unbounded count, sent modulo 2**24 and stepping ~1/3 of the range, is recovered exactly.
    u.reset()
    truth = [k * 5_000_000 for k in range(12)]
    assert [u.update(t % mod) for t in truth] == truth
