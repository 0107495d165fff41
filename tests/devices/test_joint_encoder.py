"""A joint's encoder as the host reads it: the catalogue's count width, and the rollover end to end
through real ENC_STATE frames (encode on the node side, decode on the host side)."""

import math

import pytest

from firmware_protocol.catalogue import CATALOGUE
from firmware_protocol.codec import decode, encode, messages
from rig.devices.encoder import JointEncoder
from rig.loading import load_config

BITS = CATALOGUE.spec("ENC_STATE").signal("count").length


def frame(count_on_wire: int):
    msg = messages.ENC_STATE(
        node=1,
        count=count_on_wire,
        enabled=True,
        brake_engaged=False,
        fault=False,
        watchdog_tripped=False,
        counter=0,
    )
    return encode(msg)


def wire(count: int) -> int:
    """What a node puts in the signed field: its unbounded count modulo 2**BITS, as two's complement."""
    half = 1 << (BITS - 1)
    return (count + half) % (1 << BITS) - half


def test_the_width_comes_from_the_catalogue():
    assert BITS == 24
    assert JointEncoder(load_config().joints[0].encoder, BITS).bits == 24


def test_rollover_through_frames_both_ways():
    enc = JointEncoder(load_config().joints[0].encoder, BITS)
    rad_per_count = 2 * math.pi / 98304  # 4096 counts/rev x 24
    half = 1 << (BITS - 1)
    truth = [half - 3 + k for k in range(6)] + [half + 2 - k for k in range(8)]  # up over +2^23, back
    got = []
    for c in truth:
        fid, data = frame(wire(c))
        got.append(enc.update(decode(fid, data).count))
    assert [c for c, _ in got] == truth
    assert got[5][1] == pytest.approx(truth[5] * rad_per_count, rel=1e-15)


def test_reset_reads_the_next_count_around_zero_again():
    enc = JointEncoder(load_config().joints[0].encoder, BITS)
    enc.update(100)
    enc.update(5_000_000)  # a jump of 5e6 counts (under half the range): followed as motion
    enc.reset()
    assert enc.update(wire(-7))[0] == -7
