"""The attachments' own duties: a failure of the nodes is reported, a host that stops reading (a full pty
or TCP socket) never blocks the rig."""

import contextlib
import socket
import threading
import time

import can
import pytest
import serial

from firmware_protocol import codec
from sim_backend.attach.inproc import InProcAttachment
from sim_backend.attach.pty import MAX_PENDING, PtyEndpoint
from sim_backend.attach.socketcand import SocketcandAttachment
from sim_backend.attach.virtual import VirtualAttachment
from sim_backend.errors import SimError
from sim_backend.faults import NodeHooks
from sim_backend.simrig import SimRig


class Broken(NodeHooks):
    def encoder_counts(self, t, node_id, counts):
        raise RuntimeError("encoder exploded")


def test_an_exception_in_the_nodes_fails_the_hosts_send_and_is_raised_again_at_stop(cfg):
    sim = InProcAttachment(cfg, channel="test-sim-broken", rig=SimRig(cfg, hooks=Broken()))
    sim.start()
    bus = can.Bus(interface="uarm-sim", channel="test-sim-broken")
    try:
        with pytest.raises(SimError, match="RuntimeError: encoder exploded"):  # the nodes run in this send
            bus.send(can.Message(arbitration_id=0x080, data=b"\x00", is_extended_id=False))
        with pytest.raises(SimError, match="RuntimeError: encoder exploded"):
            sim.check()
    finally:
        bus.shutdown()
        with pytest.raises(SimError, match="sim uarm-sim attachment failed"):
            sim.stop()


def test_an_exception_in_the_virtual_attachments_thread_is_raised_at_stop(cfg):
    sim = VirtualAttachment(cfg, channel="test-sim-broken-virtual", rig=SimRig(cfg, hooks=Broken()))
    bus = can.Bus(interface="virtual", channel="test-sim-broken-virtual")
    sim.start()
    try:
        bus.send(can.Message(arbitration_id=0x080, data=b"\x00", is_extended_id=False))
        deadline = time.monotonic() + 5.0  # the poll thread takes the frame within its 20 ms poll
        while sim._thread.alive and time.monotonic() < deadline:
            time.sleep(0.01)
        with pytest.raises(SimError, match="RuntimeError: encoder exploded"):
            sim.check()
    finally:
        bus.shutdown()
        with pytest.raises(SimError, match="encoder exploded"):
            sim.stop()


def test_a_busy_port_is_a_clear_error_and_leaves_nothing_open(cfg):
    taken = socket.socket()
    taken.bind(("127.0.0.1", 0))
    taken.listen(1)
    port = taken.getsockname()[1]
    try:
        sim = SocketcandAttachment(cfg, port=port)
        with pytest.raises(SimError, match=f"cannot listen on 127.0.0.1:{port}"):
            sim.start()
        sim.stop()  # harmless after a failed start
    finally:
        taken.close()


def test_a_pty_without_a_host_discards_output_and_never_blocks():
    pty = PtyEndpoint(record_end=b"\r")
    try:
        assert not pty.connected
        for _ in range(4 * MAX_PENDING // 10):
            pty.write(b"t70420100\r")  # heartbeats to nobody: a bus without a listener
        assert pty.unheard_bytes == 4 * MAX_PENDING // 10 * 10 and pty.dropped_bytes == 0
        start = time.monotonic()
        assert pty.read(0.05) == b""
        assert time.monotonic() - start >= 0.04  # waited (no busy loop on the hung-up master)
    finally:
        pty.close()


def test_a_host_that_stops_reading_loses_whole_records_only():
    pty = PtyEndpoint(record_end=b"\r")
    port = serial.serial_for_url(pty.path, timeout=0.2)
    try:
        assert pty.connected
        line = b"t70420100\r"
        for _ in range(4 * MAX_PENDING // len(line)):  # four times what is kept for a silent host
            pty.write(line)
        assert pty.dropped_bytes > 0 and pty.dropped_bytes % len(line) == 0
        got = b""
        while True:  # drain what the pty holds, then what the endpoint kept
            pty.flush()
            chunk = port.read(65536)
            if not chunk:
                break
            got += chunk
        assert len(got) > MAX_PENDING // 2
        assert got.count(line) * len(line) == len(got)  # nothing but whole lines
    finally:
        port.close()
        pty.close()


def test_remote_and_extended_frames_reach_no_node_over_virtual(cfg):
    with VirtualAttachment(cfg, channel="test-sim-odd-frames") as sim:
        bus = can.Bus(interface="virtual", channel="test-sim-odd-frames")
        try:
            bus.send(can.Message(arbitration_id=0x080, is_remote_frame=True, is_extended_id=False))
            bus.send(can.Message(arbitration_id=0x080, data=b"\x00", is_extended_id=True))
            bus.send(can.Message(arbitration_id=0x555, data=b"\x00", is_extended_id=False))
            deadline = time.monotonic() + 5.0
            while time.monotonic() < deadline:
                with sim.lock:
                    seen = dict(sim.rig.counters)
                if sum(seen.values()) == 3:
                    break
                time.sleep(0.01)
        finally:
            bus.shutdown()
    assert seen == {"remote": 1, "extended": 1, "unknown_id": 1}
    assert sim.rig.syncs == 0
    assert codec  # the frames above are the catalogue's ids, sent raw on purpose


def _socketcand_host(sim: SocketcandAttachment) -> socket.socket:
    """A raw socketcand client that opens the bus, enters rawmode and then never reads again."""
    host = socket.socket()
    host.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)  # small: the server's output backs up soon
    host.settimeout(5.0)
    host.connect(("127.0.0.1", sim.port))
    sim._receive(5.0)  # accept: "< hi >"
    for command in (f"< open {sim.bus_name} >", "< rawmode >"):
        host.sendall(command.encode())
        while not sim._receive(0.5) and sim._buffer:  # until the command is parsed and answered
            pass
    assert sim._raw
    sim._client.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4096)
    sim._quiet_until = 0.0  # past the handshake's settle time
    return host


def test_a_socketcand_host_that_stops_reading_loses_whole_frames_and_never_blocks_the_rig(cfg):
    sim = SocketcandAttachment(cfg, rig=SimRig(cfg))
    sim._open()  # no poll thread: the test drives the attachment itself
    host = None
    try:
        host = _socketcand_host(sim)
        frames = [(0x704, b"\x01\x02\x03\x04\x05\x06\x07\x08")] * 5
        record = len("< frame 704 1234567890.123456 0102030405060708 >")
        done = threading.Event()

        def flood() -> None:
            for _ in range(20_000):  # 4.6 MB: far beyond the small socket buffers and what is kept
                sim._transmit(frames, 0.0)
            done.set()

        worker = threading.Thread(target=flood, daemon=True)
        worker.start()
        worker.join(30.0)  # a bound on a hang, not a timing: the flood takes well under a second here
        assert done.is_set(), "a host that stopped reading blocked the rig's transmit"
        assert sim.dropped_bytes > 0 and sim.dropped_bytes % record == 0
        got = b""
        host.settimeout(0.2)
        with contextlib.suppress(TimeoutError):
            while True:  # drain what the socket holds, then what the attachment kept
                sim._receive(0.0)  # flushes the kept output
                chunk = host.recv(65536)
                if not chunk:
                    break
                got += chunk
        text = got.decode()
        assert text.startswith("< hi >< ok >< ok >")
        body = text[len("< hi >< ok >< ok >"):]
        assert len(body) > 0 and len(body) % record == 0 and body.count("< frame 704 ") * record == len(body)
    finally:
        if host is not None:
            host.close()
        sim._close()


ANSWER_WAIT_S = 10.0  # bound on one SYNC's answers over loopback TCP (a fraction of a ms when well)
CYCLES_TO_THE_END = 5000  # full torque reaches the end of the rule's reach in ~800 SYNCs


def test_a_host_that_drives_the_arm_off_the_rule_faults_the_drives_and_the_server_serves_on(cfg, sim_server):
    """Any local client may enable the drives and command full torque (CAN has no authentication): the
    plant cannot follow the arm beyond the rule's reach, and the real rig's drives would stall against
    its end stop. So: every drive faults (overcurrent), brakes and disables, and the rig answers on."""
    server = sim_server("--attach", "socketcand", "--watchdog", "sync")
    host, port = server.where.split(":")
    bus = can.Bus(interface="socketcand", channel=cfg.bus.can.channel, host=host, port=int(port))
    joints = {j.node_id for j in cfg.joints}

    def cycle(k: int) -> list:
        """SYNC k; the messages until its five answers, or until every drive has said FAULT."""
        bus.send(can.Message(arbitration_id=0x080, data=codec.encode(codec.messages.SYNC(k % 16))[1],
                             is_extended_id=False))
        got, answers, deadline = [], 0, time.monotonic() + ANSWER_WAIT_S
        while answers < 5:
            left = deadline - time.monotonic()
            assert left > 0, f"SYNC {k}: {answers} of 5 answers within {ANSWER_WAIT_S} s; saw {got}"
            msg = bus.recv(min(left, 0.1))
            if msg is None:
                continue
            m = codec.decode(msg.arbitration_id, bytes(msg.data))
            got.append(m)
            answers += type(m).__name__ in ("ENC_STATE", "DAQ_A", "DAQ_B")
            if {x.node for x in got if type(x).__name__ == "FAULT"} == joints:
                break
        return got

    try:
        for command in (codec.NmtCommand.ENABLE, codec.NmtCommand.BRAKE_OFF):
            fid, data = codec.encode(codec.messages.NMT(command=command, target_node=0))
            bus.send(can.Message(arbitration_id=fid, data=data, is_extended_id=False))
        faults = []
        for k in range(CYCLES_TO_THE_END):
            faults = [m for m in cycle(k) if type(m).__name__ == "FAULT"]
            if faults:
                break
            fid, data = codec.encode(codec.messages.TORQUE_CMD(3.2, 3.2, 3.2, counter=k % 16))
            bus.send(can.Message(arbitration_id=fid, data=data, is_extended_id=False))
        assert {m.node for m in faults} == joints, f"no fault after {k + 1} SYNCs at full torque"
        assert {m.fault_code for m in faults} == {codec.FaultCode.OVERCURRENT}
        for j in range(k + 1, k + 21):  # the rig answers on, the arm held by its brakes where it stopped
            states = [m for m in cycle(j) if type(m).__name__ == "ENC_STATE"]
            assert len(states) == 3 and all(m.counter == j % 16 for m in states)
    finally:
        bus.shutdown()
    code, out, err = server.stop()
    assert code == 0, err
    assert "driven off the rule" in out and "overcurrent" in out and "Traceback" not in err
