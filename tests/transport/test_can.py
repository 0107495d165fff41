"""The CAN transport over python-can: virtual (a unique channel per test), a bus that cannot be opened,
and SocketCAN vcan0 where the kernel has it."""

import socket
import uuid

import can
import pytest

from rig.config.bus import CanBusConfig
from rig.errors import RigError
from rig.loading import load_config
from rig.transport import CanTransport, Frame, open_transport

SHORT = 0.05  # s: a receive that must time out; long enough to see a frame already queued in-process


def channel() -> str:
    return f"test-{uuid.uuid4().hex}"


@pytest.fixture
def pair():
    ch = channel()
    peer = can.Bus(interface="virtual", channel=ch)
    transport = CanTransport.open(CanBusConfig(interface="virtual", channel=ch))
    yield transport, peer
    transport.close()
    peer.shutdown()


def test_frames_both_ways_and_the_tap_sees_them(pair):
    transport, peer = pair
    seen = []
    transport.tap = seen.append
    transport.send(0x080, b"\x05")
    out = peer.recv(SHORT)
    assert (out.arbitration_id, bytes(out.data), out.is_extended_id) == (0x080, b"\x05", False)
    peer.send(can.Message(arbitration_id=0x181, data=b"\x01\x02\x03\x04", is_extended_id=False))
    got = transport.recv(SHORT)
    assert isinstance(got, Frame) and (got.id, got.data) == (0x181, b"\x01\x02\x03\x04")
    assert [(m.arbitration_id, m.is_rx) for m in seen] == [(0x080, False), (0x181, True)]
    assert transport.stats["sent"] == 1 and transport.stats["received"] == 1


def test_error_remote_and_extended_frames_are_counted_not_returned(pair):
    transport, peer = pair
    seen = []
    transport.tap = seen.append
    peer.send(can.Message(is_error_frame=True, arbitration_id=0x20000004, data=b"\x00" * 8))
    peer.send(can.Message(arbitration_id=0x181, is_remote_frame=True, is_extended_id=False, dlc=4))
    peer.send(can.Message(arbitration_id=0x181, data=b"\x01\x02\x03\x04", is_extended_id=True))
    assert transport.recv(SHORT) is None
    assert transport.stats["error_frames"] == 1 and transport.stats["ignored_frames"] == 2
    assert transport.stats["received"] == 0
    assert len(seen) == 3 and all(m.is_rx for m in seen)  # the trace still shows them


def test_recv_times_out_with_none(pair):
    transport, _ = pair
    assert transport.recv(0.0) is None
    assert transport.recv(SHORT) is None


def test_options_are_passed_through_to_python_can():
    cfg = CanBusConfig(interface="virtual", channel=channel(), options={"receive_own_messages": True})
    with CanTransport.open(cfg) as transport:
        transport.send(0x100, b"\x00" * 7)
        assert transport.recv(SHORT).id == 0x100


def test_context_manager_always_shuts_the_bus_down():
    cfg = CanBusConfig(interface="virtual", channel=channel())
    with pytest.raises(ZeroDivisionError), CanTransport.open(cfg) as transport:
        bus = transport._bus
        raise ZeroDivisionError
    assert transport.closed and bus._is_shutdown
    transport.close()  # a second close is harmless


def test_open_transport_follows_the_config():
    cfg = load_config()
    cfg = cfg.model_copy(update={"bus": cfg.bus.model_copy(update={"can": CanBusConfig(channel=channel())})})
    with open_transport(cfg) as transport:
        assert isinstance(transport, CanTransport) and transport.name.startswith("virtual:test-")


def test_a_bus_that_cannot_be_opened_names_interface_channel_and_reason():
    with pytest.raises(RigError) as info:
        CanTransport.open(CanBusConfig(interface="nonexistent", channel="can7"))
    msg = str(info.value)
    assert "'nonexistent'" in msg and "'can7'" in msg and "Unknown interface type" in msg


def _vcan_unavailable() -> str | None:
    if not hasattr(socket, "AF_CAN"):
        return "this Python has no AF_CAN (not Linux)"
    try:
        s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    except OSError as exc:
        return f"the kernel refuses AF_CAN sockets ({exc.strerror}): no SocketCAN here"
    try:
        s.bind(("vcan0",))
    except OSError as exc:
        return f"no vcan0 ({exc.strerror}): modprobe vcan; ip link add vcan0 type vcan; ip link set up vcan0"
    finally:
        s.close()
    return None


@pytest.mark.skipif(_vcan_unavailable() is not None, reason=str(_vcan_unavailable()))
def test_socketcan_vcan0_round_trip():
    peer = can.Bus(interface="socketcan", channel="vcan0")
    try:
        with CanTransport.open(CanBusConfig(interface="socketcan", channel="vcan0")) as transport:
            transport.send(0x080, b"\x03")
            out = peer.recv(1.0)
            assert (out.arbitration_id, bytes(out.data)) == (0x080, b"\x03")
            peer.send(can.Message(arbitration_id=0x182, data=b"\x00\x01\x02\x03", is_extended_id=False))
            assert transport.recv(1.0).data == b"\x00\x01\x02\x03"
    finally:
        peer.shutdown()
