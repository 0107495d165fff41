"""Every attachment shows the same rig: python-can's own drivers and pyserial, across processes.

Each test runs one lockstep script (heartbeats, activate, 40 SYNC cycles with torques) over a medium
and compares every ENC_STATE/DAQ frame with what a SimRig in this process answers to the same frames:
equal bytes mean equal states for equal commands, whatever carries them.
"""

import signal

import can
import serial

from firmware_protocol.framing import FrameDecoder, encode_frame
from sim_backend.attach.virtual import virtual_sim

SEED = 5


def _can_io(bus: can.BusABC):
    def send(fid: int, data: bytes) -> None:
        bus.send(can.Message(arbitration_id=fid, data=data, is_extended_id=False))

    def recv(timeout: float):
        msg = bus.recv(timeout)
        return None if msg is None else (msg.arbitration_id, bytes(msg.data))

    return send, recv


def test_virtual_in_process(cfg, lockstep, reference):
    with virtual_sim(cfg, seed=SEED, channel="test-sim-attach-virtual") as sim:
        bus = can.Bus(interface="virtual", channel="test-sim-attach-virtual")
        try:
            got = lockstep(*_can_io(bus))
        finally:
            bus.shutdown()
        with sim.lock:
            assert sim.rig.syncs == 40
    assert got == reference(cfg, SEED)


def test_slcan_pty_from_another_process_through_python_cans_driver(cfg, sim_server, lockstep, reference):
    server = sim_server("--attach", "slcan", "--seed", str(SEED), "--watchdog", "sync", via_cli=True)
    bus = can.Bus(interface="slcan", channel=server.where, bitrate=cfg.bus.can.bitrate, sleep_after_open=0)
    try:
        got = lockstep(*_can_io(bus))
    finally:
        bus.shutdown()
    code, out, err = server.stop(sig=signal.SIGINT)  # Ctrl-C: a clean stop, not a traceback
    assert code == 0, err
    assert "stopped after 40 SYNCs" in out
    assert got == reference(cfg, SEED)


def test_serial_pty_from_another_process_through_pyserial_and_framing(cfg, sim_server, lockstep, reference):
    server = sim_server("--attach", "serial", "--seed", str(SEED), "--watchdog", "sync")
    port = serial.serial_for_url(server.where, timeout=0)
    decoder = FrameDecoder()
    pending: list[tuple[int, bytes]] = []

    def send(fid: int, data: bytes) -> None:
        port.write(encode_frame(fid, data))

    def recv(timeout: float):
        if not pending:
            port.timeout = timeout
            pending.extend(decoder.feed(port.read(max(1, port.in_waiting))))
        return pending.pop(0) if pending else None

    try:
        port.write(b"\x13\x37garbage\x00\x05\x00")  # line noise first: the sim's decoder must resync
        got = lockstep(send, recv)
    finally:
        port.close()
    code, out, err = server.stop()
    assert code == 0, err
    assert got == reference(cfg, SEED)
    # The one bad packet allowed: a heartbeat the sim wrote while pyserial's open was flushing the input
    # queue may arrive cut (a window of microseconds); the decoder then drops that piece and resyncs.
    assert decoder.stats.crc_errors + decoder.stats.framing_errors <= 1


def test_socketcand_loopback_from_another_process_through_python_can(cfg, sim_server, lockstep, reference):
    server = sim_server("--attach", "socketcand", "--seed", str(SEED), "--watchdog", "sync")
    host, port = server.where.split(":")
    bus = can.Bus(interface="socketcand", channel=cfg.bus.can.channel, host=host, port=int(port))
    try:
        got = lockstep(*_can_io(bus))
    finally:
        bus.shutdown()
    code, out, err = server.stop()
    assert code == 0, err
    assert host == "127.0.0.1"
    assert got == reference(cfg, SEED)
