"""The attachments' own duties: a failure of the nodes is reported, a full pty never blocks the rig."""

import socket
import time

import can
import pytest
import serial

from firmware_protocol import codec
from sim_backend.attach.pty import MAX_PENDING, PtyEndpoint
from sim_backend.attach.socketcand import SocketcandAttachment
from sim_backend.attach.virtual import VirtualAttachment
from sim_backend.errors import SimError
from sim_backend.faults import NodeHooks
from sim_backend.rig import SimRig


class Broken(NodeHooks):
    def encoder_counts(self, t, node_id, counts):
        raise RuntimeError("encoder exploded")


def test_an_exception_in_the_nodes_fails_the_hosts_send_and_is_raised_again_at_stop(cfg):
    sim = VirtualAttachment(cfg, channel="test-sim-broken", rig=SimRig(cfg, hooks=Broken()))
    bus = can.Bus(interface="virtual", channel="test-sim-broken")
    sim.start()
    try:
        with pytest.raises(SimError, match="RuntimeError: encoder exploded"):  # the nodes run in this send
            bus.send(can.Message(arbitration_id=0x080, data=b"\x00", is_extended_id=False))
        with pytest.raises(SimError, match="RuntimeError: encoder exploded"):
            sim.check()
    finally:
        bus.shutdown()
        with pytest.raises(SimError, match="sim virtual attachment failed"):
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
