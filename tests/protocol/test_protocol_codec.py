"""The fast codec agrees with cantools bit for bit, both directions, over the full range of every signal."""

from __future__ import annotations

import enum
import math

import cantools
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_protocol import codec
from firmware_protocol.catalogue import CATALOGUE, SignalSpec
from firmware_protocol.errors import ProtocolError, SignalValueError

DB = CATALOGUE.database  # the same DBC, node-agnostic, decoded by cantools itself
SPECS = list(CATALOGUE)
NAMES = [s.name for s in SPECS]


def _value(s: SignalSpec) -> st.SearchStrategy:
    if s.kind == "bool":
        return st.booleans()
    if s.kind == "enum":
        return st.sampled_from(list(CATALOGUE.enums[s.enum]))
    if s.kind == "int":
        return st.integers(s.minimum, s.maximum)
    # floats anywhere in [min, max], and exact multiples of the scale (the values decode produces)
    grid = st.integers(s.raw_min, s.raw_max).map(lambda raw: raw * s.scale)
    return st.floats(s.minimum, s.maximum, allow_nan=False) | grid


def _message(spec) -> st.SearchStrategy:
    fields = {s.name: _value(s) for s in spec.signals}
    if spec.node_addressed:
        fields["node"] = st.integers(spec.node_min, spec.node_max)
    return st.fixed_dictionaries(fields).map(lambda kw: codec.messages.__dict__[spec.name](**kw))


def _signals(msg) -> dict:
    return {s.name: getattr(msg, s.name) for s in type(msg).spec.signals}


@pytest.mark.parametrize("name", NAMES)
def test_encode_agrees_with_cantools(name):
    spec = CATALOGUE.spec(name)
    ref = DB.get_message_by_name(name)

    @settings(max_examples=200, deadline=None)
    @given(_message(spec))
    def check(msg):
        fid, data = codec.encode(msg)
        assert fid == spec.frame_id(msg.node if spec.node_addressed else 0)
        assert data == ref.encode(_signals(msg), strict=True)  # strict: cantools accepts it too
        assert codec.encoder(type(msg))(msg) == (fid, data)  # the cached encoder is encode's own

    check()


def test_encoder_of_a_class_outside_the_catalogue_names_it():
    with pytest.raises(SignalValueError, match="no encoder for tuple"):
        codec.encoder(tuple)


@pytest.mark.parametrize("name", NAMES)
def test_decode_agrees_with_cantools(name):
    spec = CATALOGUE.spec(name)
    ref = DB.get_message_by_name(name)
    nodes = st.integers(spec.node_min, spec.node_max) if spec.node_addressed else st.just(0)

    @settings(max_examples=200, deadline=None)
    @given(st.binary(min_size=spec.length, max_size=spec.length), nodes)
    def check(data, node):
        expected = ref.decode(data, decode_choices=False)
        bad_choice = [s.name for s in spec.signals if s.kind == "enum" and expected[s.name] not in s.choices]
        if bad_choice:
            with pytest.raises(SignalValueError, match=bad_choice[0]):
                codec.decode(spec.frame_id(node), data)
            return
        msg = codec.decode(spec.frame_id(node), data)
        assert type(msg).__name__ == name
        if spec.node_addressed:
            assert msg.node == node
        for s in spec.signals:
            got, want = getattr(msg, s.name), expected[s.name]
            if s.kind == "float":
                assert isinstance(got, float) and got.hex() == float(want).hex()
            else:
                assert got == want
                assert isinstance(got, {"bool": bool, "int": int, "enum": enum.IntEnum}[s.kind])
        # and back, when every value is inside its DBC range (decode, like cantools, does not check it)
        if all(s.kind == "float" or s.minimum <= getattr(msg, s.name) <= s.maximum for s in spec.signals):
            assert codec.encode(msg)[1] == ref.encode(_signals(msg), strict=True)

    check()


@pytest.mark.parametrize("name", NAMES)
def test_every_signal_at_both_ends_of_its_range(name):
    spec = CATALOGUE.spec(name)
    ref = DB.get_message_by_name(name)
    for end in ("minimum", "maximum"):
        values = {}
        for s in spec.signals:
            if s.kind == "enum":
                values[s.name] = (min if end == "minimum" else max)(CATALOGUE.enums[s.enum])
            else:
                values[s.name] = getattr(s, end) if s.kind != "bool" else end == "maximum"
        kw = dict(values, node=spec.node_max) if spec.node_addressed else values
        msg = codec.message_type(name)(**kw)
        assert codec.encode(msg)[1] == ref.encode(values, strict=True)
        back = codec.decode(*codec.encode(msg))
        assert back == msg or all(math.isclose(a, b, abs_tol=1e-12) for a, b in zip(back, msg, strict=True))


@settings(max_examples=500, deadline=None)
@given(st.floats(-3.2769, 3.2768) | st.sampled_from([-3.2768, 3.2767, -3.27680001, 3.27670001, 3.27675]))
def test_torque_range_check_is_cantools_strict_one(torque):
    """Accepted exactly when cantools' strict encode accepts it (same |scale| * 1e-6 tolerance)."""
    ref = DB.get_message_by_name("TORQUE_CMD")
    values = {"torque_1": torque, "torque_2": 0.0, "torque_3": 0.0, "counter": 0}
    try:
        want = ref.encode(values, strict=True)
    except (cantools.database.EncodeError, ValueError, OverflowError):
        want = None
    msg = codec.messages.TORQUE_CMD(**values)
    if want is None:
        with pytest.raises(SignalValueError, match="torque_1"):
            codec.encode(msg)
    else:
        assert codec.encode(msg)[1] == want


def test_typed_messages_and_enums():
    m = codec.messages
    hb = m.HEARTBEAT(node=3, state=codec.NodeState.OPERATIONAL, counter=7, boot=1)
    assert hb.frame_id == 0x703 and type(hb).spec is CATALOGUE.spec("HEARTBEAT")
    assert hb._fields == ("node", "state", "counter", "boot")
    fid, data = codec.encode(hb)
    back = codec.decode(fid, data)
    assert back == hb and back.state is codec.NodeState.OPERATIONAL
    assert codec.message_type("TORQUE_CMD") is m.TORQUE_CMD
    choices = CATALOGUE.spec("NMT").signal("command").choices
    assert choices[codec.NmtCommand.BRAKE_ON] == "brake_on"  # the numbers come from the DBC
    assert set(codec.MESSAGE_TYPES) == set(NAMES)


def test_torque_resolution_and_rounding():
    """0.1 mN·m a bit: a command comes back within half a bit (5e-5 N·m) of what was asked."""
    for torque in (0.0, 1e-4, -1e-4, 0.12345, -1.99996, 2.0):
        data = codec.encode(codec.messages.TORQUE_CMD(torque, -torque, torque / 2, 5))[1]
        back = codec.decode(0x100, data)
        assert abs(back.torque_1 - torque) <= 0.5e-4 + 1e-12
        assert back.counter == 5


def test_integer_fields_take_integral_values_only():
    enc = codec.messages.ENC_STATE
    exact = codec.encode(enc(2, 5, True, False, False, False, 1))
    assert codec.encode(enc(2.0, 5.0, 1.0, 0, False, False, 1.0)) == exact  # integral floats: the same frame
    with pytest.raises(SignalValueError, match=r"ENC_STATE node 2 \(0x182\): field count: expected an int"):
        codec.encode(enc(2, 5.5, True, False, False, False, 1))
    with pytest.raises(SignalValueError, match=r"field counter: expected an integer"):
        codec.encode(enc(2, 5, True, False, False, False, 1.5))
    with pytest.raises(SignalValueError, match=r"field node: 2.5"):
        codec.encode(enc(2.5, 5, True, False, False, False, 1))
    with pytest.raises(ProtocolError):
        codec.encode(enc(2, "5", True, False, False, False, 1))
    fid, _ = codec.encode(enc(3.0, 5, True, False, False, False, 1))
    assert fid == 0x183 and type(fid) is int
