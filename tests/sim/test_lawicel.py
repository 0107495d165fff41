"""The adapter side of SLCAN, byte for byte, as python-can's slcan driver and LAWICEL adapters expect."""

from sim_backend.attach.lawicel import ERROR, OK, HostFrame, LawicelAdapter


def test_open_close_and_bitrate_answer_cr_as_python_can_sends_them():
    a = LawicelAdapter()
    # python-can's set_bitrate: C, S8, "" (no data bitrate), O
    replies, frames = a.feed(b"C\rS8\r\rO\r")
    assert replies == OK * 4 and frames == []
    assert a.is_open and a.bitrate_code == 8
    assert a.feed(b"C\r") == (OK, [])
    assert not a.is_open


def test_refusals_answer_bel_and_are_counted():
    a = LawicelAdapter()
    assert a.feed(b"t0801A5\r") == (ERROR, [])  # a frame on a closed channel
    a.feed(b"O\r")
    assert a.feed(b"O\r") == (ERROR, [])  # already open
    assert a.feed(b"S8\r") == (ERROR, [])  # bitrate only while closed
    assert a.feed(b"t08012\r") == (ERROR, [])  # dlc 1 but half a byte
    assert a.feed(b"t8001A5\r") == (ERROR, [])  # 0x800 is not an 11-bit id
    assert a.feed(b"t0809" + b"00" * 9 + b"\r") == (ERROR, [])  # dlc 9
    assert a.feed(b"?\r") == (ERROR, [])
    assert a.refused == 7


def test_standard_extended_and_remote_frames_from_the_host():
    a = LawicelAdapter()
    a.feed(b"O\r")
    replies, frames = a.feed(b"t1007000102030405A6\rT123456782BEEF\rr1802\r")
    assert replies == b"z\rZ\rz\r"
    assert frames == [
        HostFrame(0x100, bytes([0, 1, 2, 3, 4, 5, 0xA6])),
        HostFrame(0x12345678, b"\xbe\xef", is_extended_id=True),
        HostFrame(0x180, b"", is_remote_frame=True),
    ]


def test_a_command_split_across_reads_is_reassembled():
    a = LawicelAdapter()
    a.feed(b"O\r")
    assert a.feed(b"t08") == (b"", [])
    assert a.feed(b"01") == (b"", [])
    assert a.feed(b"05\r") == (b"z\r", [HostFrame(0x080, b"\x05")])


def test_an_overlong_line_is_refused_once_and_the_next_command_works():
    a = LawicelAdapter()
    a.feed(b"O\r")
    replies, frames = a.feed(b"t" + b"0" * 500 + b"\rt0801A5\r")
    assert replies == ERROR + b"z\r" and frames == [HostFrame(0x080, b"\xa5")]
    assert a.overlong == 1


def test_version_serial_status_and_outgoing_frames():
    a = LawicelAdapter()
    assert a.feed(b"V\rN\rF\r")[0] == b"V1013\rNSIM1\rF00\r"
    assert a.format_frame(0x701, b"\x01\x00") is None  # nothing leaves while the channel is closed
    a.feed(b"O\r")
    assert a.format_frame(0x701, b"\x01\x00") == b"t70120100\r"
    assert a.format_frame(0x080, b"") == b"t0800\r"
    a.feed(b"C\rZ1\rO\r")
    assert a.format_frame(0x701, b"\x01\x00", now_s=1.5) == b"t7012010005DC\r"  # 1500 ms
