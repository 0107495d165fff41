"""The C framing (firmware_protocol/csrc, extension _cframing) against the Python reference, in one process.

Encoding must be byte for byte the Python's; a C-backed FrameDecoder must give, after every feed, the
same frames, FramingStats, last_error (type and message), partial-packet buffer and overflow state as a
Python-backed one fed the same pieces; framing.c's own streaming decoder (what a firmware keeps) the
same frames and counts. Skipped, with the reason, only when the extension is not built.
"""

from __future__ import annotations

import os
import random
import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_protocol import cobs, cores, framing, framing_core
from firmware_protocol.cores import ENV
from firmware_protocol.crc import CHECK, crc16
from firmware_protocol.errors import CrcError, FramingError

pytestmark = pytest.mark.skipif(not cores.built("framing"), reason=f"not built: {cores.automatic('framing')}")

C = framing_core.module("compiled") if cores.built("framing") else None
LIMIT = framing.max_packet_bytes(framing.CLASSIC_MAX_PAYLOAD)


def python_only(fn, *args):
    """fn(*args) with the Python reference as the automatic choice, whatever is built."""
    with cores.forcing("python", "framing"):
        return fn(*args)


# ---- primitives -----------------------------------------------------------------------------------------


@given(st.binary(max_size=300), st.integers(0, 0xFFFF))
def test_crc_is_the_python_crc(data, start):
    assert C.crc16(b"123456789") == CHECK
    assert C.crc16(data, start) == crc16(data, start)


COBS_EDGES = [b"", b"\x00", b"\x00" * 3, bytes(range(1, 255)), bytes(range(1, 254)), bytes(range(1, 256)),
              b"\x00" + bytes(range(1, 255)), bytes(range(1, 255)) + b"\x00",
              b"\xff" * 254 + b"\x00" + b"\xff",
              b"\x01" * 508, b"\x01" * 509, b"\x01" * 507]


@pytest.mark.parametrize("data", COBS_EDGES, ids=range(len(COBS_EDGES)))
def test_cobs_edges_are_the_python_bytes(data):
    assert C.cobs_encode(data) == cobs.encode(data)
    assert C.cobs_decode(cobs.encode(data)) == data


@given(st.binary(max_size=800))
def test_cobs_encode_is_the_python_bytes(data):
    assert C.cobs_encode(data) == cobs.encode(data)


@settings(max_examples=400)
@given(st.binary(max_size=40).map(lambda b: bytes(x if x % 7 else 0 for x in b)))
def test_cobs_decode_refuses_what_the_python_refuses(packet):
    """Any bytes (zeros on purpose, groups that run past the end): None exactly where cobs.decode raises."""
    try:
        want = cobs.decode(packet)
    except FramingError:
        want = None
    assert C.cobs_decode(packet) == want


# ---- encoding -------------------------------------------------------------------------------------------


def _payloads(n: int) -> list[bytes]:
    """Lengths n: zeros at every position, 0xFF runs, all zeros, all 0xFF, a count."""
    out = [bytes(n), b"\xff" * n, bytes(range(1, n + 1))]
    out += [bytes(0 if i == k else 0xFF for i in range(n)) for k in range(n)]
    out += [bytes(0 if i == k else 0x11 for i in range(n)) for k in range(n)]
    return out


def test_every_id_and_classic_length_is_the_python_bytes():
    """All 2048 ids at each classic length 0..8 (ids whose bytes are 0x00 or 0xFF, the 0x7FF edge)."""
    for fid in range(framing.MAX_ID + 1):
        for n in range(framing.CLASSIC_MAX_PAYLOAD + 1):
            payload = bytes((fid + k) & 0xFF for k in range(n))
            want = python_only(framing.encode_frame, fid, payload)
            assert C.encode_frame(fid, payload, 8) == want, (fid, n)


@pytest.mark.parametrize("n", [*range(9), 12, 16, 20, 24, 32, 48, 63, 64])
def test_payload_patterns_are_the_python_bytes(n):
    for fid in (0x000, 0x001, 0x0FF, 0x100, 0x700, 0x7FF):
        for payload in _payloads(n):
            want = python_only(framing.encode_frame, fid, payload, 64)
            assert C.encode_frame(fid, payload, 64) == want
            assert C.encode_frame(fid, bytearray(payload), 64) == want
            assert framing.encode_frame(fid, payload, 64) == want  # the automatic choice, C here


@settings(max_examples=300)
@given(st.lists(st.tuples(st.integers(0, 0x7FF), st.binary(max_size=64)), max_size=40))
def test_bursts_are_the_python_bytes(frames):
    want = python_only(framing.encode_frames, frames, 64)
    assert C.encode_frames(frames, 64) == want
    assert C.encode_frames(tuple(frames), 64) == want
    assert framing.encode_frames(iter(frames), 64) == want  # a generator: read once, by the C


@pytest.mark.parametrize("frames, phrase", [
    ([(0x800, b"")], "serial frame: id 2048 is not an 11-bit CAN id"),
    ([(0x100, b""), (-1, b"")], "serial frame: id -1 is not an 11-bit CAN id"),
    ([(0x100, bytes(9))], "payload of 9 bytes, over 8"),
    ([(0x182, b"\x01"), (0x182, bytes(12))],
     "serial frame ENC_STATE node 2 (0x182): payload of 12 bytes, over 8"),
    ([(1.0, b"")], "serial frame: id 1.0 is not an 11-bit CAN id"),
])
def test_what_the_c_refuses_the_python_explains(frames, phrase):
    """The C returns None for a frame it refuses; the public function raises the Python's error, the same
    text with the C built as without it."""
    assert C.encode_frames(frames, 8) is None and C.encode_frame(*frames[-1], 8) is None
    messages = []
    for encode in (framing.encode_frames, lambda f: python_only(framing.encode_frames, f)):
        with pytest.raises(FramingError) as err:
            encode(frames)
        messages.append(str(err.value))
    assert messages[0] == messages[1] and phrase in messages[0]


def test_what_the_c_does_not_read_the_python_encodes():
    """Payloads as lists of ints, a bool id, frames as lists, a payload over 64 with a wide max: the
    Python's result, from the automatic choice too."""
    cases = [([(0x101, [1, 0, 2])], 8), ([(True, b"\x00")], 8), ([[0x102, b"\x05"]], 8),
             ([(0x103, bytes(70))], 80)]
    for frames, most in cases:
        assert framing.encode_frames(frames, most) == python_only(framing.encode_frames, frames, most)
    assert framing.encode_frames([]) == b"" == C.encode_frames([], 8)


# ---- decoding -------------------------------------------------------------------------------------------


def _reserved(fid: int, payload: bytes = b"\x01") -> bytes:
    """A packet with a good CRC and an id over 11 bits: only the reserved-bit check refuses it."""
    body = bytes((fid >> 8, fid & 0xFF)) + payload
    crc = crc16(body)
    return b"\x00" + cobs.encode(body + bytes((crc >> 8, crc & 0xFF))) + b"\x00"


def _flipped(wire: bytes, at: int, bit: int) -> bytes:
    bad = bytearray(wire)
    bad[at] ^= 1 << bit
    return bytes(bad)


def _streams() -> dict[str, bytes]:
    rnd = random.Random(11)
    good = [framing.encode_frame(rnd.randrange(0x800), rnd.randbytes(rnd.randrange(9))) for _ in range(6)]
    enc = framing.encode_frame(0x182, b"\x01\x02\x00\x04")
    return {
        "good": b"".join(good),
        "burst": framing.encode_frames([(0x181 + i, bytes(4)) for i in range(3)] + [(0x284, bytes(7))] * 2),
        "garbage": rnd.randbytes(40) + good[0] + bytes(rnd.randrange(1, 256) for _ in range(30)) + good[1],
        "truncated": good[0][:-4] + good[1] + good[2][:3],
        "crc flips": b"".join(_flipped(enc, 1 + k % (len(enc) - 2), k % 8) for k in range(12)) + good[3],
        "reserved id": _reserved(0x800) + _reserved(0xFFFF, b"") + good[4] + _reserved(0x0F00, bytes(8)),
        "short": b"\x00\x01\x00\x02\x01\x00\x03\x01\x01\x00" + good[5],
        "cobs past the end": b"\x00\x09\x01\x02\x00\x05\x01\x00" + good[0],
        "over-long": (b"\x55" * LIMIT + b"\x00" + b"\x55" * (LIMIT + 1) + b"\x00" + b"\x55" * (3 * LIMIT)
                      + good[1]),
        "over-long, no end": good[2] + b"\x66" * (2 * LIMIT + 5),
        "idle": b"\x00" * 5 + good[3] + b"\x00" * 3,
    }


STREAMS = _streams()


def _state(dec: framing.FrameDecoder) -> tuple:
    err = dec.last_error
    return (dec.stats, type(err), str(err) if err else None, bytes(dec._buf), dec._overflow)


def _same_after_each_feed(pieces, max_payload=8):
    c = framing.FrameDecoder(max_payload, core="compiled")
    py = framing.FrameDecoder(max_payload, core="python")
    assert c.core == "compiled" and py.core == "python"
    for k, piece in enumerate(pieces):
        got, want = c.feed(piece), py.feed(piece)
        assert got == want, k
        assert _state(c) == _state(py), k
    return py


@pytest.mark.parametrize("name", list(STREAMS))
def test_decoders_agree_split_at_every_byte(name):
    stream = STREAMS[name]
    for k in range(len(stream) + 1):
        _same_after_each_feed([stream[:k], stream[k:]])
    _same_after_each_feed([stream[i : i + 1] for i in range(len(stream))])
    py = _same_after_each_feed([stream])
    errors = py.stats.crc_errors + py.stats.framing_errors
    assert (errors == 0) == (name in ("good", "burst", "idle")), py.stats  # each stream means what it says


@pytest.mark.parametrize("max_payload", [0, 8, 64])
def test_decoders_agree_on_random_streams_in_random_pieces(max_payload):
    rnd = random.Random(max_payload)
    limit = framing.max_packet_bytes(max_payload)
    for _ in range(200):
        parts = []
        for _ in range(rnd.randrange(1, 12)):
            kind = rnd.randrange(6)
            if kind == 0:
                parts.append(rnd.randbytes(rnd.randrange(20)))
            elif kind == 1:
                parts.append(b"\x77" * rnd.randrange(limit - 2, limit + 3))
            elif kind == 2:
                payload = rnd.randbytes(rnd.randrange(max_payload + 1))
                parts.append(_reserved(rnd.randrange(0x800, 0x10000), payload))
            else:
                payload = rnd.randbytes(rnd.randrange(min(max_payload + 3, 65)))  # some over the decoder's
                wire = framing.encode_frame(rnd.randrange(0x800), payload, 64)
                if kind == 3:
                    wire = _flipped(wire, rnd.randrange(1, len(wire) - 1), rnd.randrange(8))
                parts.append(wire[: rnd.randrange(len(wire) + 1)] if kind == 4 else wire)
        stream, pieces, i = b"".join(parts), [], 0
        while i < len(stream):
            step = rnd.randrange(1, 30)
            pieces.append(stream[i : i + step])
            i += step
        _same_after_each_feed(pieces, max_payload)


def test_feed_takes_what_the_python_takes():
    """bytearray and memoryview through the C; a list of ints, and a str (an error), through the Python."""
    stream = STREAMS["garbage"]
    c, py = framing.FrameDecoder(core="compiled"), framing.FrameDecoder(core="python")
    for piece in (bytearray(stream[:30]), memoryview(stream[30:60]), list(stream[60:])):
        assert c.feed(piece) == py.feed(piece) and _state(c) == _state(py)
    for dec in (c, py):
        with pytest.raises(TypeError):
            dec.feed("text")


def test_errors_are_the_python_errors():
    """A CRC flip and a reserved-bit id through the C-backed decoder: the Python's classes and messages."""
    dec = framing.FrameDecoder(core="compiled")
    assert dec.feed(_flipped(framing.encode_frame(0x182, b"\x01\x02\x03\x04"), 5, 4)) == []
    assert isinstance(dec.last_error, CrcError)
    assert "ENC_STATE node 2 (0x182): field crc" in str(dec.last_error)
    assert dec.feed(_reserved(0x1234)) == []
    assert str(dec.last_error) == "serial frame: field id: 0x1234 has reserved bits set"
    assert dec.stats == framing.FramingStats(frames=0, crc_errors=1, framing_errors=1,
                                             bytes_discarded=dec.stats.bytes_discarded)


@pytest.mark.parametrize("value, core", [("1", "python"), ("0", "compiled"), (None, "compiled")])
def test_the_automatic_choice_follows_the_environment(value, core):
    """UARM_PURE_PYTHON, read when firmware_protocol starts (a process of its own): encode_frame and a
    FrameDecoder run what the registry says."""
    env = {k: v for k, v in os.environ.items() if k != ENV}
    if value is not None:
        env[ENV] = value
    code = ("from firmware_protocol import cores, framing, framing_core as f;"
            " print(cores.automatic('framing')); print(framing.FrameDecoder().core, f.module() is None)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, env=env)
    assert done.returncode == 0, done.stderr
    said, ran = done.stdout.splitlines()
    assert ran == f"{core} {core == 'python'}"
    c = cores.COMPONENTS["framing"]
    assert said == (f"python ({ENV} is set)" if core == "python" else f"compiled ({c.extension}: {c.what})")


def test_forcing_sets_the_automatic_choice_for_a_while():
    before = cores.automatic("framing")
    with cores.forcing("python", "framing"):
        assert framing.FrameDecoder().core == "python" and cores.automatic("framing") == "python (asked for)"
        with cores.forcing("compiled", "framing"):
            assert framing.FrameDecoder().core == "compiled"
        assert framing_core.module() is None
    assert cores.automatic("framing") == before


# ---- framing.c's own streaming decoder (the state a firmware keeps) --------------------------------------


FRAMING_KINDS = {"long", "cobs", "short", "payload", "reserved"}  # framing.c's names of a FramingError


@pytest.mark.parametrize("name", list(STREAMS))
def test_stream_decoder_counts_as_the_python(name):
    stream = STREAMS[name]
    rnd = random.Random(name)
    for _ in range(20):
        fw, py, i = C.StreamDecoder(8), framing.FrameDecoder(core="python"), 0
        while i < len(stream):
            step = rnd.randrange(1, 25)
            assert fw.feed(stream[i : i + step]) == py.feed(stream[i : i + step])
            s = py.stats
            assert fw.stats == (s.frames, s.crc_errors, s.framing_errors, s.bytes_discarded)
            err = py.last_error
            kinds = {""} if err is None else {"crc"} if isinstance(err, CrcError) else FRAMING_KINDS
            assert fw.last in kinds, (fw.last, err)
            if not py._overflow:
                assert fw.pending == bytes(py._buf)
            i += step
