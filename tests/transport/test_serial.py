"""The serial transport: the framed protocol over pyserial's loop:// and over a pty, garbage and CRC
failures counted by the decoder and surfaced in the statistics, every read bounded."""

import os
import time

import pytest

from firmware_protocol.framing import encode_frame
from rig.config.bus import SerialBusConfig
from rig.errors import RigError
from rig.loading import load_config
from rig.transport import open_transport
from rig.transport.serial_port import SerialTransport

SHORT = 0.05  # s: a receive that must time out; loop:// and a pty deliver written bytes well within it


@pytest.fixture
def loop():
    with SerialTransport.open(SerialBusConfig(url="loop://")) as t:
        yield t


def test_round_trip_through_the_framing(loop):
    seen = []
    loop.tap = seen.append
    loop.send(0x182, b"\x10\x00\x00\x1b")
    loop.send(0x080, b"\x00")  # a payload that is all zero bytes: COBS must carry it
    assert loop.recv(SHORT)[:2] == (0x182, b"\x10\x00\x00\x1b")
    assert loop.recv(SHORT)[:2] == (0x080, b"\x00")
    assert loop.recv(SHORT) is None
    assert [(m.arbitration_id, m.is_rx) for m in seen] == [
        (0x182, False),
        (0x080, False),
        (0x182, True),
        (0x080, True),
    ]
    assert loop.stats["sent"] == 2 and loop.stats["received"] == 2


def test_garbage_and_crc_failures_are_counted_and_good_frames_survive(loop):
    good = encode_frame(0x181, b"\x01\x02\x03\x04")
    corrupt = bytearray(encode_frame(0x182, b"\x05\x06\x07\x08"))
    corrupt[4] ^= 0x40  # a payload bit flipped in transit: the CRC must catch it
    garbage = b"\x13\x37boot log of a node\r\n"
    loop._port.write(garbage + good + bytes(corrupt) + good)
    assert loop.recv(SHORT)[:2] == (0x181, b"\x01\x02\x03\x04")
    assert loop.recv(SHORT)[:2] == (0x181, b"\x01\x02\x03\x04")
    assert loop.recv(SHORT) is None
    s = loop.stats
    assert s["received"] == 2 and s["crc_errors"] == 1
    assert s["framing_errors"] == 1  # the garbage run, cut off by the good frame's leading delimiter
    assert s["bytes_discarded"] == len(garbage) + len(corrupt) - 2  # both delimiters are not discarded


def test_a_frame_split_across_reads_is_reassembled(loop):
    data = encode_frame(0x384, b"\x00\x01\x02\x03\x04\x05\x06")
    loop._port.write(data[:5])
    assert loop.recv(0.01) is None  # half a frame is not a frame
    loop._port.write(data[5:])
    assert loop.recv(SHORT)[:2] == (0x384, b"\x00\x01\x02\x03\x04\x05\x06")


def test_over_a_pty_device_path():
    master, slave = os.openpty()
    try:
        with SerialTransport.open(SerialBusConfig(url=os.ttyname(slave))) as t:
            os.write(master, b"noise" + encode_frame(0x701, b"\x01\x00"))
            assert t.recv(1.0)[:2] == (0x701, b"\x01\x00")
            t.send(0x080, b"\x03")
            assert os.read(master, 64) == encode_frame(0x080, b"\x03")
    finally:
        os.close(master)
        os.close(slave)


def test_open_transport_picks_serial_from_the_config():
    cfg = load_config()
    cfg = cfg.model_copy(update={"bus": cfg.bus.model_copy(update={"kind": "serial"})})
    with open_transport(cfg) as t:
        assert isinstance(t, SerialTransport) and t.name == "serial:loop://"
    assert t.closed


def test_a_port_that_cannot_be_opened_names_the_url():
    with pytest.raises(RigError, match=r"cannot open serial port '/dev/does-not-exist-uarm'"):
        SerialTransport.open(SerialBusConfig(url="/dev/does-not-exist-uarm"))


# --- a device node and a socket:// line are read and written on their descriptor ----------------------

# one SYNC's answers: three ENC_STATE, DAQ_A, DAQ_B
BURST = [(0x181, b"\x01\x02\x03\x04"), (0x182, b"\x00\x00\x00\x10"), (0x183, b"\x05\x06\x07\x08"),
         (0x284, b"\x00\x01\x02\x03\x04\x05\x06"), (0x384, b"\x06\x05\x04\x03\x02\x01\x00")]


@pytest.fixture
def pty_line():
    """(master fd, transport on the slave): the master stands for the rig's end of the cable."""
    master, slave = os.openpty()
    t = SerialTransport.open(SerialBusConfig(url=os.ttyname(slave)))
    os.close(slave)  # the transport holds its own descriptor
    yield master, t
    t.close()
    try:
        os.close(master)
    except OSError:
        pass  # a test closed it


def test_a_burst_written_at_once_is_taken_in_one_read_and_parsed_into_every_frame(pty_line):
    from firmware_protocol.framing import encode_frames

    master, t = pty_line
    assert t.direct
    os.write(master, encode_frames(BURST))
    got = [t.recv(1.0)[:2] for _ in BURST]
    assert got == BURST
    assert t.reads == 1  # one read syscall carried the five frames; the rest came from the queue
    assert t.stats["received"] == 5


def test_a_receive_sleeps_in_the_kernel_and_wakes_when_bytes_come(pty_line):
    import threading

    master, t = pty_line
    timer = threading.Timer(0.1, os.write, (master, encode_frame(0x701, b"\x05\x01")))
    timer.start()
    try:
        start = time.process_time()
        wall = time.monotonic()
        frame = t.recv(5.0)
        cpu, waited = time.process_time() - start, time.monotonic() - wall
    finally:
        timer.join()
    assert frame[:2] == (0x701, b"\x05\x01")
    assert waited < 5.0  # it woke on the data, not at its timeout
    # A busy-wait would burn about as much CPU as the wait lasted (>= 0.1 s); blocked in select it burns
    # next to none. Half the wait is a bound that no scheduler's accounting granularity (a few ms) blurs.
    assert cpu < waited / 2


def test_a_receive_with_nothing_coming_returns_none_at_its_timeout(pty_line):
    _, t = pty_line
    wall = time.monotonic()
    assert t.recv(SHORT) is None
    assert time.monotonic() - wall >= SHORT  # select waits the whole timeout (µs resolution)


def test_a_line_whose_far_end_closed_is_a_clear_error(pty_line):
    master, t = pty_line
    os.close(master)
    with pytest.raises(RigError, match=r"serial:/dev/pts/\d+: .*closed at the far end"):
        t.recv(SHORT)


def test_over_a_socket_line_with_nodelay_and_a_clear_end():
    import socket

    from firmware_protocol.framing import encode_frames

    server = socket.create_server(("127.0.0.1", 0))
    port = server.getsockname()[1]
    try:
        t = SerialTransport.open(SerialBusConfig(url=f"socket://127.0.0.1:{port}"))
        peer, _ = server.accept()
        try:
            assert t.direct
            sock = t._port._socket
            assert sock.getsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY)  # a frame goes out at once
            t.send(0x080, b"\x07")
            assert peer.recv(64) == encode_frame(0x080, b"\x07")
            peer.sendall(encode_frames(BURST))
            assert [t.recv(1.0)[:2] for _ in BURST] == BURST
            peer.close()
            with pytest.raises(RigError, match=r"closed at the far end"):
                t.recv(1.0)
        finally:
            t.close()
            peer.close()
    finally:
        server.close()
