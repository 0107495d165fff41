"""Bad input: a ProtocolError naming the frame (name, id in hex) and the field; fuzzing finds no other."""

from __future__ import annotations

import random

import pytest

from firmware_protocol import codec, framing
from firmware_protocol.catalogue import CATALOGUE
from firmware_protocol.errors import (
    CrcError,
    FrameLengthError,
    FramingError,
    ProtocolError,
    SignalValueError,
    UnknownFrameError,
)

M = codec.messages


def _enc_state(**over):
    kw = dict(node=2, count=0, enabled=True, brake_engaged=False, fault=False, watchdog_tripped=False,
              counter=0)
    kw.update(over)
    return M.ENC_STATE(**kw)


def test_unknown_frame_id():
    with pytest.raises(UnknownFrameError, match=r"unknown frame id 0x555"):
        codec.decode(0x555, b"\x00")
    with pytest.raises(UnknownFrameError, match=r"0x1A0"):
        codec.decode(0x1A0, b"\x00" * 4)  # ENC_STATE base + 32: past the last node


def test_wrong_length_names_frame_and_sizes():
    with pytest.raises(FrameLengthError, match=r"ENC_STATE node 2 \(0x182\): payload of 3 bytes, expected 4"):
        codec.decode(0x182, b"\x00\x00\x00")
    with pytest.raises(FrameLengthError, match=r"TORQUE_CMD \(0x100\): payload of 8 bytes, expected 7"):
        codec.decode(0x100, bytes(8))
    with pytest.raises(FrameLengthError, match=r"not bytes"):
        codec.decode(0x182, None)


@pytest.mark.parametrize("msg,field", [
    (_enc_state(count=1 << 23), "count"),
    (_enc_state(count=-(1 << 23) - 1), "count"),
    (_enc_state(counter=16), "counter"),
    (_enc_state(enabled=2), "enabled"),
    (_enc_state(node=0), "node"),
    (_enc_state(node=32), "node"),
    (M.TORQUE_CMD(torque_1=0.0, torque_2=3.3, torque_3=0.0, counter=0), "torque_2"),
    (M.TORQUE_CMD(torque_1=float("nan"), torque_2=0.0, torque_3=0.0, counter=0), "torque_1"),
    (M.TORQUE_CMD(torque_1=0.0, torque_2=0.0, torque_3=float("-inf"), counter=0), "torque_3"),
    (M.TORQUE_CMD(torque_1=None, torque_2=0.0, torque_3=0.0, counter=0), "torque_1"),
    (M.FAULT(node=1, fault_code=99, detail=0, node_state=0), "fault_code"),
    (M.FAULT(node=1, fault_code=1, detail=70000, node_state=0), "detail"),
    (M.NMT(command=0, target_node=0), "command"),
    (M.DAQ_A(4, 40000, 0, 0, False, False, False, 0), "ch_1"),
])
def test_out_of_range_on_encode_names_the_field(msg, field):
    spec = type(msg).spec
    with pytest.raises(SignalValueError) as info:
        codec.encode(msg)
    text = str(info.value)
    assert spec.name in text and f"field {field}:" in text and "(0x" in text


def test_unknown_choice_on_decode_names_the_field():
    with pytest.raises(SignalValueError, match=r"HEARTBEAT node 1 \(0x701\): field state: raw value 9"):
        codec.decode(0x701, b"\x09\x00\x01")


def test_not_a_message():
    with pytest.raises(SignalValueError, match="not a message class"):
        codec.encode((1, 2, 3))


def test_truncated_and_corrupted_serial_frames():
    good = framing.encode_frame(0x182, b"\x01\x02\x03\x04")[1:-1]  # one packet, delimiters removed
    with pytest.raises(CrcError, match=r"ENC_STATE node 2 \(0x182\): field crc"):
        framing.decode_packet(good[:3] + bytes([good[3] ^ 0x10]) + good[4:])
    with pytest.raises(FramingError, match="truncated"):
        framing.decode_packet(good[:-2])
    with pytest.raises(FramingError):
        framing.decode_packet(b"\x02\x05")  # valid COBS, too short for id + CRC
    with pytest.raises(FramingError, match="longer than any valid frame"):
        framing.decode_packet(b"\x01" * 40)


# --- fuzz: random input of every kind reaches only ProtocolError --------------------------------------

N_INPUTS = 100_000  # per decoder: the codec's decode, the stream decoder, decode_packet (~2 s each here)


def test_fuzz_decode_random_ids_and_payloads():
    rnd = random.Random(20130001)
    valid = list(CATALOGUE.frame_ids())
    decoded = errors = 0
    for i in range(N_INPUTS):
        fid = rnd.choice(valid) if i % 2 else rnd.randrange(0x800)
        length = rnd.randrange(10) if i % 3 else CATALOGUE.lookup(valid[i % len(valid)])[0].length
        data = rnd.randbytes(length)
        try:
            codec.decode(fid, data)
            decoded += 1
        except ProtocolError:
            errors += 1
    assert decoded > 1000 and errors > 1000  # both paths were exercised


def test_fuzz_encode_random_values():
    rnd = random.Random(7)
    junk = [None, "1", 1.5, float("nan"), -1, 1 << 70, True, 3, -(1 << 40), b"\x00", 0.25]
    accepted = refused = 0
    for _ in range(20_000):
        cls = codec.message_type(rnd.choice(list(codec.MESSAGE_TYPES)))
        msg = cls(*(rnd.choice(junk) for _ in cls._fields))
        try:
            fid, data = codec.encode(msg)
        except ProtocolError:
            refused += 1
            continue
        accepted += 1
        # What encodes must come back as it went, equal and not merely close: integer signals refuse the
        # non-integers, and the only scaled ones (TORQUE_CMD, 1e-4 N·m a step) get 0.25 and 1.5 N·m,
        # whole numbers of steps.
        assert codec.decode(fid, data) == msg, msg
    assert accepted > 100 and refused > 1000, (accepted, refused)  # both paths ran (557 and 19443 here)


def test_fuzz_framing_streams_and_packets():
    rnd = random.Random(11)
    dec = framing.FrameDecoder()
    good = [framing.encode_frame(rnd.randrange(0x800), rnd.randbytes(rnd.randrange(9))) for _ in range(200)]
    recovered = 0
    for _ in range(N_INPUTS):
        garbage = rnd.randbytes(rnd.randrange(30))
        frame = rnd.choice(good)
        recovered += len(dec.feed(garbage + frame))  # a good frame after any garbage is never lost
        try:
            framing.decode_packet(rnd.randbytes(rnd.randrange(20)))
        except ProtocolError:
            pass
    assert recovered >= N_INPUTS
    assert dec.stats.framing_errors + dec.stats.crc_errors > 0 and dec.stats.bytes_discarded > 0
