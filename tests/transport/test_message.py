"""CheapCopyMessage must be indistinguishable from can.Message: same fields made, same fields copied."""

import copy

import can
import pytest

from firmware_protocol import cores
from rig.transport import message
from rig.transport.message import CheapCopyMessage

_chal = cores.choose("hal", "compiled") if cores.built("hal") else None

FIELDS = [s for s in can.Message.__slots__ if s != "__weakref__"]


def fields(m: can.Message) -> dict:
    return {f: getattr(m, f) for f in FIELDS}


def test_frame_has_the_fields_can_message_gives():
    for fd in (False, True):
        ours = message.frame(0x181, b"\x01\x02\x03", timestamp=2.5, channel="vcan0", is_rx=False,
                                      is_fd=fd)
        theirs = can.Message(timestamp=2.5, arbitration_id=0x181, data=b"\x01\x02\x03", is_extended_id=False,
                             channel="vcan0", is_rx=False, is_fd=fd, check=False)
        assert fields(ours) == fields(theirs)
        assert type(ours.data) is bytearray and ours.dlc == 3


def test_deepcopy_is_equal_and_independent():
    m = message.frame(0x100, b"\xaa\xbb", timestamp=1.0, channel="x")
    m.is_error_frame, m.bitrate_switch, m.error_state_indicator = True, True, True
    c = copy.deepcopy(m)
    assert type(c) is CheapCopyMessage and c is not m
    assert fields(c) == fields(m)
    c.data[0] = 0  # the virtual bus restamps and edits its copy: the sender's frame must not change
    c.timestamp, c.is_rx = 9.0, False
    assert m.data == bytearray(b"\xaa\xbb") and m.timestamp == 1.0 and m.is_rx


def test_the_positional_frame_is_the_same_message():
    from rig.transport.message import frame

    assert fields(frame(0x181, b"\x01", 2.5, "vcan0", False, True)) == fields(
        message.frame(0x181, b"\x01", timestamp=2.5, channel="vcan0", is_rx=False, is_fd=True))


def test_copy_message_copies_any_can_message_as_a_receiver_sees_it():
    """What the uarm-sim channel hands a listener: every field of the sender's stock can.Message, its own
    data, restamped with the receiver's time and channel."""
    from rig.transport.message import copy_message

    for kind in ({}, {"is_remote_frame": True, "dlc": 3, "data": None}, {"is_extended_id": True},
                 {"is_fd": True, "bitrate_switch": True, "error_state_indicator": True, "data": bytes(12)}):
        kw = {"arbitration_id": 0x123, "data": b"\xaa\xbb", "is_extended_id": False, **kind}
        sent = can.Message(timestamp=1.0, channel="tx", is_rx=False, **kw)
        c = copy_message(sent, 7.0, "rx", True)
        want = fields(can.Message(timestamp=7.0, channel="rx", is_rx=True, **kw))
        assert fields(c) == want, kind
        assert c.data is not sent.data


# ---- makers(): the compiled Maker (rig._chal) against the Python reference ------------------------------

def _cores() -> list:
    built = pytest.param("compiled", marks=pytest.mark.skipif(
        not cores.built("hal"), reason=f"rig._chal is not built: {cores.automatic('hal')}"))
    return ["python", built]


def _typed(m: can.Message) -> dict:
    """Every field with its type: True and 1 compare equal, a message must not trade one for the other."""
    return {f: (type(getattr(m, f)), getattr(m, f)) for f in FIELDS}


@pytest.mark.parametrize("core", _cores())
def test_a_made_message_is_the_reference_frame_field_by_field(core):
    from rig.transport.message import frame, makers

    one = makers(core).frame
    payload = bytearray(b"\x00\x11\x22")
    argsets = [
        (0x181, b""), (0x181, b"\x01"), (0x7FF, bytes(8), 1.5), (0x080, b"\x01", 2.0, "uarm-sim:x"),
        (0x100, payload, 3.25, None, False), (0x100, memoryview(b"\xaa\xbb"), 4.0, "c", True, True),
        (0x123, [1, 2, 3], 5.0, 7, 0, 1),  # whatever frame() is given is stored as given
    ]
    for args in argsets:
        ours, ref = one(*args), frame(*args)
        assert type(ours) is type(ref)
        assert _typed(ours) == _typed(ref), args
        assert ours.data is not args[1]
    made = one(0x100, payload, 1.0)
    payload[0] = 0xFF  # the message keeps a copy, as bytearray(data) does
    assert made.data == bytearray(b"\x00\x11\x22") and made.dlc == 3


@pytest.mark.parametrize("core", _cores())
def test_a_made_burst_is_the_reference_burst(core):
    from rig.transport.message import burst, makers

    many = makers(core).burst
    frames = [(0x181 + i, bytes([i]) * (i + 1)) for i in range(3)] + [(0x284, bytes(7)), [0x384, b"\x05"]]
    ours, ref = many(frames, 12.5, "uarm-sim:uarm"), burst(frames, 12.5, "uarm-sim:uarm")
    assert [_typed(m) for m in ours] == [_typed(m) for m in ref]
    assert many([], 1.0, None) == []
    for bad, error in (([(0x181, b"", 0)], ValueError), ([(0x181,)], ValueError), ([5], TypeError),
                       ([(0x181, None)], TypeError), (None, TypeError)):
        with pytest.raises(error):
            burst(bad, 1.0, None)
        with pytest.raises(error):
            many(bad, 1.0, None)


@pytest.mark.parametrize("core", _cores())
def test_a_made_message_holds_its_fields_and_lets_them_go(core):
    """Reference counts: each field holds one reference while the message lives, none after (a leak here
    would grow by seven messages a cycle)."""
    import sys

    from rig.transport.message import makers

    one, many, _ = makers(core)
    fid, ts, channel = 10**20, float("1.234567"), object()  # objects of their own, not cached constants
    before = [sys.getrefcount(x) for x in (fid, ts, channel)]
    m = one(fid, b"\x01", ts, channel)
    assert [sys.getrefcount(x) for x in (fid, ts, channel)] == [n + 1 for n in before]
    del m
    ms = many([(fid, b"\x01"), (fid, b"\x02")], ts, channel)
    assert [sys.getrefcount(x) for x in (fid, ts, channel)] == [n + 2 for n in before]
    del ms
    assert [sys.getrefcount(x) for x in (fid, ts, channel)] == before


def test_the_maker_refuses_a_class_without_python_can_slots():
    if _chal is None:
        pytest.skip(f"rig._chal is not built: {cores.automatic('hal')}")

    class Loose:  # attributes in a __dict__, not slots at fixed offsets
        timestamp = arbitration_id = None

    from rig.transport.base import Frame

    with pytest.raises(TypeError, match="is not a plain __slots__ field"):
        _chal.Maker(Loose, Frame, message.accept)
    with pytest.raises(TypeError, match="tuple subclass"):
        _chal.Maker(CheapCopyMessage, dict, message.accept)
    with pytest.raises(TypeError):
        _chal.Maker(CheapCopyMessage, Frame, message.accept).one(0x100)  # frame() needs id and data


def test_the_python_fallback_is_the_registrys_choice():
    from rig.transport.message import accept, burst, frame, makers

    with cores.forcing("python", "hal"):
        assert makers() == (frame, burst, accept)


@pytest.mark.parametrize("core", _cores())
def test_accepting_a_received_message_is_the_reference(core):
    """Every kind of message a python-can bus hands the host: the same Frame (or None), the same is_rx."""
    from rig.transport.base import Frame
    from rig.transport.message import accept, makers

    take = makers(core).accept

    def received() -> list:
        kw = {"timestamp": 3.5, "channel": "x", "is_rx": False}
        return [
            can.Message(arbitration_id=0x181, data=b"\x01\x02", is_extended_id=False, **kw),
            message.frame(0x7FF, bytes(8), 4.0, "y", False),
            can.Message(arbitration_id=0x181, data=b"", is_extended_id=False, **kw),
            can.Message(arbitration_id=0x1ABCDEF, data=b"\x01", is_extended_id=True, **kw),
            can.Message(arbitration_id=0x181, is_remote_frame=True, dlc=2, is_extended_id=False, **kw),
            can.Message(arbitration_id=0, is_error_frame=True, data=b"\x04", **kw),
        ]

    for ours, ref in zip(received(), received(), strict=True):
        got, want = take(ours), accept(ref)
        assert type(got) is type(want) and got == want
        assert type(got) is Frame or got is None
        assert _typed(ours) == _typed(ref)  # is_rx set, nothing else touched
        if got is not None:
            assert type(got.data) is bytes and got.data is not ours.data

    class Duck:  # not a can.Message: the Python reference takes it, as it takes any such object
        timestamp, arbitration_id, data = 1.0, 0x100, bytearray(b"\x09")
        is_error_frame = is_remote_frame = is_extended_id = False
        is_rx = False

    duck = Duck()
    assert take(duck) == Frame(0x100, b"\x09", 1.0) and duck.is_rx is True


@pytest.mark.parametrize("core", _cores())
def test_an_accepted_frame_holds_its_fields_and_lets_them_go(core):
    import sys

    from rig.transport.message import makers

    made = makers(core)
    fid, ts = 10**20 + 1, float("7.654321")
    msg = made.frame(fid, b"\x01", ts, "x", False)
    before = [sys.getrefcount(x) for x in (fid, ts)]
    got = made.accept(msg)
    assert [sys.getrefcount(x) for x in (fid, ts)] == [n + 1 for n in before]
    del got
    assert [sys.getrefcount(x) for x in (fid, ts)] == before
