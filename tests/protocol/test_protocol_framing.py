"""Serial framing: our COBS and CRC against known vectors, and a stream decoder that resynchronises.

Every test runs twice: with the C framing under the functions (skipped, with the reason, when it is not
built) and with the Python reference alone (cores.forcing, what UARM_PURE_PYTHON=1 chooses).
"""

from __future__ import annotations

import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_protocol import cobs, cores, framing
from firmware_protocol.crc import CHECK, crc16
from firmware_protocol.errors import FramingError


@pytest.fixture(autouse=True, scope="module", params=["compiled", "python"])
def core(request):
    """The core the automatic choice runs for this module's pass (module scope: hypothesis's examples
    share it)."""
    if request.param == "compiled" and not cores.built("framing"):
        pytest.skip(f"the C framing is not built: {cores.automatic('framing')}")
    with cores.forcing(request.param, "framing"):
        assert framing.FrameDecoder().core == request.param
        yield request.param


frames_st = st.lists(st.tuples(st.integers(0, 0x7FF), st.binary(max_size=8)), max_size=12)


def test_crc_is_ccitt_false():
    assert crc16(b"123456789") == CHECK == 0x29B1
    assert crc16(b"") == 0xFFFF
    assert crc16(b"6789", crc16(b"12345")) == CHECK  # continues over pieces


def _crc_bitwise(data: bytes) -> int:
    """The CRC's definition, one bit at a time: shift left, xor the polynomial 0x1021 when a 1 falls out."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else crc << 1
            crc &= 0xFFFF
    return crc


@given(st.binary(max_size=300))
def test_crc_matches_its_definition(data):
    assert crc16(data) == _crc_bitwise(data)


def test_cobs_known_vectors():
    # the examples of Cheshire & Baker's paper / the usual test table
    assert cobs.encode(b"") == b"\x01"
    assert cobs.encode(b"\x00") == b"\x01\x01"
    assert cobs.encode(b"\x00\x00") == b"\x01\x01\x01"
    assert cobs.encode(b"\x11\x22\x00\x33") == b"\x03\x11\x22\x02\x33"
    assert cobs.encode(b"\x11\x00\x00\x00") == b"\x02\x11\x01\x01\x01"
    block = bytes(range(1, 255))  # 254 non-zero bytes
    assert cobs.encode(block) == b"\xff" + block
    assert cobs.encode(bytes(range(0, 255))) == b"\x01\xff" + bytes(range(1, 255))


@given(st.binary(max_size=700))
def test_cobs_round_trip_without_zeros(data):
    packet = cobs.encode(data)
    assert 0 not in packet and len(packet) <= len(data) + len(data) // 254 + 1
    assert cobs.decode(packet) == data


@settings(max_examples=200)
@given(frames_st, st.data())
def test_frames_survive_any_split_of_the_stream(frames, data):
    stream = framing.encode_frames(frames)
    dec = framing.FrameDecoder()
    got, i = [], 0
    while i < len(stream):
        step = data.draw(st.integers(1, 16))
        got += dec.feed(stream[i : i + step])
        i += step
    assert got == [(fid, bytes(p)) for fid, p in frames]
    assert dec.stats.frames == len(frames) and dec.stats.bytes_discarded == 0


@settings(max_examples=200)
@given(st.binary(max_size=64), frames_st)
def test_garbage_before_frames_costs_no_good_frame(garbage, frames):
    dec = framing.FrameDecoder()
    got = dec.feed(garbage)
    for fid, payload in frames:
        got += dec.feed(framing.encode_frame(fid, payload))
    # garbage may (at 2^-16 odds) hold a frame of its own; every real frame must be there, in order
    assert got[len(got) - len(frames):] == [(f, bytes(p)) for f, p in frames]


def test_corrupted_frame_is_counted_and_the_next_one_survives():
    a = framing.encode_frame(0x182, b"\x01\x02\x03\x04")
    b = framing.encode_frame(0x080, b"\x07")
    bad = bytearray(a)
    bad[5] ^= 0x10  # one bit flipped inside the packet (the byte stays non-zero: no new delimiter)
    assert bad[5] != 0
    dec = framing.FrameDecoder()
    assert dec.feed(bytes(bad) + b) == [(0x080, b"\x07")]
    assert dec.stats.crc_errors == 1 and dec.stats.bytes_discarded == len(a) - 2
    assert "ENC_STATE node 2 (0x182): field crc" in str(dec.last_error)


def test_truncated_frame_is_counted_and_the_next_one_survives():
    a = framing.encode_frame(0x100, bytes(range(1, 8)))
    b = framing.encode_frame(0x181, b"\x00\x00\x00\x10")
    dec = framing.FrameDecoder()
    assert dec.feed(a[:-5] + b) == [(0x181, b"\x00\x00\x00\x10")]
    assert dec.stats.crc_errors + dec.stats.framing_errors == 1


def test_frame_length_is_bounded():
    dec = framing.FrameDecoder()
    limit = framing.max_packet_bytes(8)
    flood = b"\x55" * (10 * limit)  # no delimiter for far longer than any frame
    assert dec.feed(flood[: 3 * limit]) == []
    assert len(dec._buf) <= limit  # memory stays bounded while the flood goes on
    assert dec.feed(flood[3 * limit :] + framing.encode_frame(0x703, b"\x02\x09")) == [(0x703, b"\x02\x09")]
    assert dec.stats.framing_errors == 1 and dec.stats.bytes_discarded == len(flood)


def test_fd_payloads_need_a_wider_decoder():
    frame = framing.encode_frame(0x300, bytes(64), max_payload=64)
    assert framing.FrameDecoder(max_payload=64).feed(frame) == [(0x300, bytes(64))]
    narrow = framing.FrameDecoder()
    assert narrow.feed(frame) == [] and narrow.stats.framing_errors == 1


def test_encoder_refuses_what_the_decoder_would():
    with pytest.raises(FramingError, match="11-bit"):
        framing.encode_frame(0x800, b"")
    with pytest.raises(FramingError, match="payload of 9 bytes"):
        framing.encode_frame(0x100, bytes(9))


def test_random_noise_between_frames_at_scale():
    rnd = random.Random(3)
    dec = framing.FrameDecoder()
    sent, got = [], []
    for _ in range(2000):
        fid, payload = rnd.randrange(0x800), rnd.randbytes(rnd.randrange(9))
        sent.append((fid, payload))
        got += dec.feed(rnd.randbytes(rnd.randrange(12)) + framing.encode_frame(fid, payload))
    assert [g for g in got if g in sent] == sent
