"""The lean `uarm-sim` bus is still python-can's API: stock tools (Notifier, BufferedReader, Logger,
LogReader, filters, iteration) read and write it, the host's transport sees exactly the frames the nodes
sent, in their order, and every wait is bounded."""

from __future__ import annotations

import threading
import time

import can
import pytest

from firmware_protocol import codec
from firmware_protocol.codec import messages as M
from rig.loading import load_config
from rig.transport import CanTransport
from sim_backend.attach.inproc import inproc_sim
from sim_backend.simrig import SimRig

# A reader woken by a send gets the frame at once; on this shared 2-core machine a thread can still be
# descheduled for a few hundred ms, so "at once" is asserted as well under the 5 s it would otherwise wait.
WOKEN_WITHIN_S = 2.0
LONG_WAIT_S = 5.0
ENABLE = (codec.NmtCommand.ENABLE, codec.NmtCommand.BRAKE_OFF)


def _msg(message) -> can.Message:
    fid, data = codec.encode(message)
    return can.Message(arbitration_id=fid, data=data, is_extended_id=False)


def _drain(transport: CanTransport) -> None:
    while transport.recv(0.0) is not None:
        pass


def test_the_transport_receives_exactly_what_the_nodes_sent_in_order():
    """Byte for byte, frame for frame: the host's transport over uarm-sim against a twin SimRig (same
    config, same seed) driven directly with the same frames."""
    cfg = load_config()
    twin = SimRig(cfg, seed=3)
    expected = list(twin.boot(0.0))
    with inproc_sim(cfg, seed=3, channel="api-identical") as sim:
        host = sim.host_config(cfg)
        with CanTransport.open(host.bus.can) as transport:
            got = []
            frame = transport.recv(0.0)
            while frame is not None:
                got.append((frame.id, frame.data))
                frame = transport.recv(0.0)
            sent = [codec.encode(M.NMT(cmd, 0)) for cmd in ENABLE]
            for k in range(40):
                sent.append(codec.encode(M.SYNC(counter=k % 16)))
                sent.append(codec.encode(M.TORQUE_CMD(0.05, -0.02, 0.0, counter=k % 16)))
            for fid, data in sent:
                transport.send(fid, data)
                expected += twin.handle(fid, data)
                frame = transport.recv(0.0)
                while frame is not None:
                    assert type(frame.data) is bytes
                    got.append((frame.id, frame.data))
                    frame = transport.recv(0.0)
            stats = transport.stats
    assert got == [(fid, bytes(data)) for fid, data in expected]
    assert len(got) > 200  # the SYNCs were answered (5 frames each), not only heartbeats
    assert stats["sent"] == len(sent) and stats["received"] == len(got)


def test_a_notifier_on_a_second_bus_hears_the_host_and_the_nodes_in_order(tmp_path):
    """python-can's own Notifier thread, a BufferedReader and a Logger (candump format) on a listener bus;
    can.LogReader reads the log back: the same frames as the reader got."""
    cfg = load_config()
    log = tmp_path / "heard.log"
    with inproc_sim(cfg, seed=0, channel="api-notifier"):
        listener = can.Bus(interface="uarm-sim", channel="api-notifier")
        host = can.Bus(interface="uarm-sim", channel="api-notifier")
        while listener.recv(0.0) is not None:  # the boot heartbeats: not what this test is about
            pass
        reader = can.BufferedReader()
        logger = can.Logger(str(log))
        notifier = can.Notifier(listener, [reader, logger], timeout=0.05)
        try:
            host.send(_msg(M.SYNC(counter=1)))
            heard = []
            deadline = time.monotonic() + LONG_WAIT_S
            while len(heard) < 6 and time.monotonic() < deadline:
                m = reader.get_message(0.1)
                if m is not None:
                    heard.append(m)
        finally:
            notifier.stop(timeout=LONG_WAIT_S)
            logger.stop()
            host.shutdown()
            listener.shutdown()
    names = [type(codec.decode(m.arbitration_id, bytes(m.data))).__name__ for m in heard]
    assert names == ["SYNC", "ENC_STATE", "ENC_STATE", "ENC_STATE", "DAQ_A", "DAQ_B"]
    assert all(m.is_rx and m.channel == "uarm-sim:api-notifier" and m.timestamp > 1e9 for m in heard)
    logged = list(can.LogReader(str(log)))
    assert [(m.arbitration_id, bytes(m.data)) for m in logged] == [(m.arbitration_id, bytes(m.data))
                                                                 for m in heard]


def test_a_waiting_reader_is_woken_by_a_send_and_by_shutdown():
    """With idle heartbeats 10 s apart, a reader left to its timer would sleep through the test: it
    must be woken by the frame (and by shutdown) instead."""
    cfg = load_config()
    cfg = cfg.model_copy(update={"timing": cfg.timing.model_copy(update={"heartbeat_period_s": 10.0})})
    with inproc_sim(cfg, seed=0, channel="api-wake"):
        host = can.Bus(interface="uarm-sim", channel="api-wake")
        listener = can.Bus(interface="uarm-sim", channel="api-wake")
        try:
            while listener.recv(0.0) is not None:  # boot heartbeats
                pass
            got: list = []
            t = threading.Thread(target=lambda: got.append((listener.recv(LONG_WAIT_S), time.monotonic())))
            t.start()
            time.sleep(0.05)  # let the reader reach its wait (if it is late, it finds the frame queued)
            sent_at = time.monotonic()
            host.send(_msg(M.SYNC(counter=1)))
            t.join(LONG_WAIT_S + 1)
            assert got and got[0][0] is not None
            assert codec.decode(got[0][0].arbitration_id, bytes(got[0][0].data)) == M.SYNC(counter=1)
            assert got[0][1] - sent_at < WOKEN_WITHIN_S

            while listener.recv(0.0) is not None:
                pass
            stopped: list = []
            t = threading.Thread(target=lambda: stopped.append((listener.recv(None), time.monotonic())))
            t.start()
            time.sleep(0.05)
            shut_at = time.monotonic()
            listener.shutdown()
            t.join(LONG_WAIT_S + 1)
            assert stopped and stopped[0][0] is None  # recv(None) returns once the bus is shut down
            assert stopped[0][1] - shut_at < WOKEN_WITHIN_S
        finally:
            host.shutdown()
            listener.shutdown()


def test_filters_are_honoured_as_python_can_defines_them():
    cfg = load_config()
    enc = codec.encode(M.ENC_STATE(node=1, count=0, enabled=True, brake_engaged=False, fault=False,
                                   watchdog_tripped=False, counter=0))[0]
    with inproc_sim(cfg, seed=0, channel="api-filters"):
        host = can.Bus(interface="uarm-sim", channel="api-filters")
        one = can.Bus(interface="uarm-sim", channel="api-filters",
                      can_filters=[{"can_id": enc, "can_mask": 0x7FF, "extended": False}])
        try:
            for cmd in ENABLE:
                host.send(_msg(M.NMT(cmd, 0)))
            host.send(_msg(M.SYNC(counter=2)))
            ids = []
            while (m := one.recv(0.0)) is not None:
                ids.append(m.arbitration_id)
            one.set_filters(None)  # and back to everything
            host.send(_msg(M.SYNC(counter=3)))
            after = []
            while (m := one.recv(0.0)) is not None:
                after.append(m.arbitration_id)
        finally:
            host.shutdown()
            one.shutdown()
    assert ids == [enc]  # node 1's ENC_STATE only: not the heartbeats, NMTs, SYNC, the other nodes
    assert len(after) == 6 and after[1] == enc  # SYNC + the 5 answers


def test_a_filtered_recv_with_a_timeout_returns_none_in_time():
    cfg = load_config()
    with inproc_sim(cfg, seed=0, channel="api-timeout"):
        bus = can.Bus(interface="uarm-sim", channel="api-timeout",
                      can_filters=[{"can_id": 0x7FF, "can_mask": 0x7FF}])  # nothing sends 0x7FF
        try:
            start = time.monotonic()
            assert bus.recv(0.2) is None  # the boot heartbeats are queued but filtered out
            waited = time.monotonic() - start
        finally:
            bus.shutdown()
    assert 0.2 <= waited < 0.2 + WOKEN_WITHIN_S


def test_error_remote_and_extended_frames_from_another_participant_are_counted():
    """A stock can.Message of each kind from a second bus: the host's transport counts them and returns
    none; the nodes ignore them (and count what they saw); the data frame after them still arrives."""
    cfg = load_config()
    with inproc_sim(cfg, seed=0, channel="api-kinds") as sim:
        host_cfg = sim.host_config(cfg)
        with CanTransport.open(host_cfg.bus.can) as transport:
            _drain(transport)
            before = transport.stats
            peer = can.Bus(interface="uarm-sim", channel="api-kinds")
            seen = []
            transport.tap = seen.append
            try:
                peer.send(can.Message(is_error_frame=True, arbitration_id=0x20000004, data=bytes(8)))
                peer.send(can.Message(arbitration_id=0x181, is_remote_frame=True, is_extended_id=False,
                                      dlc=4))
                peer.send(can.Message(arbitration_id=0x181, data=b"\x01\x02\x03\x04", is_extended_id=True))
                peer.send(can.Message(arbitration_id=0x7F0, data=b"\x09", is_extended_id=False))
                frame = transport.recv(0.5)
            finally:
                peer.shutdown()
            stats = transport.stats
    assert frame is not None and (frame.id, frame.data) == (0x7F0, b"\x09")
    assert stats["error_frames"] == 1 and stats["ignored_frames"] == 2
    assert stats["received"] - before["received"] == 1
    assert [m.is_error_frame for m in seen] == [True, False, False, False]
    assert seen[1].is_remote_frame and seen[1].dlc == 4 and seen[2].is_extended_id
    assert sim.rig.counters["remote"] == 1 and sim.rig.counters["extended"] == 1


def test_a_listener_gets_its_own_copy_of_the_hosts_frame():
    """The sender may reuse its message (python-can's contract): what a listener holds must not change."""
    cfg = load_config()
    with inproc_sim(cfg, seed=0, channel="api-copy"):
        host = can.Bus(interface="uarm-sim", channel="api-copy")
        listener = can.Bus(interface="uarm-sim", channel="api-copy")
        try:
            while listener.recv(0.0) is not None:
                pass
            msg = can.Message(arbitration_id=0x7F1, data=b"\x01\x02", is_extended_id=False)
            before = time.time()
            host.send(msg)
            msg.data[0] = 0xFF
            msg.arbitration_id = 0x7F2
            heard = listener.recv(0.0)
        finally:
            host.shutdown()
            listener.shutdown()
    assert heard is not msg and isinstance(heard, can.Message)
    assert (heard.arbitration_id, bytes(heard.data), heard.dlc) == (0x7F1, b"\x01\x02", 2)
    assert heard.is_rx and heard.channel == "uarm-sim:api-copy" and heard.timestamp >= before
    assert heard.equals(can.Message(arbitration_id=0x7F1, data=b"\x01\x02", is_extended_id=False,
                                    timestamp=heard.timestamp, channel=heard.channel), timestamp_delta=None)


def test_iterating_the_bus_as_python_can_tools_do():
    """BusABC.__iter__ (can.viewer, can.logger) calls recv(timeout=1.0) in a loop."""
    cfg = load_config()
    with inproc_sim(cfg, seed=0, channel="api-iter"):
        bus = can.Bus(interface="uarm-sim", channel="api-iter")
        try:
            first = [m for _, m in zip(range(4), bus, strict=False)]
        finally:
            bus.shutdown()
    assert [type(codec.decode(m.arbitration_id, bytes(m.data))).__name__ for m in first] == ["HEARTBEAT"] * 4


@pytest.mark.parametrize("kind", ["data", "error"])
def test_a_shut_down_bus_refuses_to_send(kind):
    cfg = load_config()
    with inproc_sim(cfg, seed=0, channel=f"api-shut-{kind}"):
        bus = can.Bus(interface="uarm-sim", channel=f"api-shut-{kind}")
        bus.shutdown()
        msg = (can.Message(arbitration_id=0x080, data=b"\x00", is_extended_id=False) if kind == "data"
               else can.Message(is_error_frame=True))
        with pytest.raises(can.CanOperationError, match="shut down"):
            bus.send(msg)
