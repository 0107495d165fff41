"""CheapCopyMessage must be indistinguishable from can.Message: same fields made, same fields copied."""

import copy

import can

from rig.transport.message import CheapCopyMessage

FIELDS = [s for s in can.Message.__slots__ if s != "__weakref__"]


def fields(m: can.Message) -> dict:
    return {f: getattr(m, f) for f in FIELDS}


def test_frame_has_the_fields_can_message_gives():
    for fd in (False, True):
        ours = CheapCopyMessage.frame(0x181, b"\x01\x02\x03", timestamp=2.5, channel="vcan0", is_rx=False,
                                      is_fd=fd)
        theirs = can.Message(timestamp=2.5, arbitration_id=0x181, data=b"\x01\x02\x03", is_extended_id=False,
                             channel="vcan0", is_rx=False, is_fd=fd, check=False)
        assert fields(ours) == fields(theirs)
        assert type(ours.data) is bytearray and ours.dlc == 3


def test_deepcopy_is_equal_and_independent():
    m = CheapCopyMessage.frame(0x100, b"\xaa\xbb", timestamp=1.0, channel="x")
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
        CheapCopyMessage.frame(0x181, b"\x01", timestamp=2.5, channel="vcan0", is_rx=False, is_fd=True))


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
