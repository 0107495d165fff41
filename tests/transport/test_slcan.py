"""uarm-slcan: python-can's slcan driver reading what is waiting in one call, on a real pty, and the HAL
across processes at 1 kHz against `rig sim-serve --attach slcan`."""

import os
import subprocess
import sys
import time

import can
import pytest
import yaml

from rig.clock import LockstepClock
from rig.config import DEFAULT_CONFIG
from rig.config.bus import CanBusConfig
from rig.hal import Rig
from rig.loading import config_from_dict
from rig.transport import CanTransport, open_transport
from rig.transport.slcan import SlcanBus

# one cycle's answers as a LAWICEL adapter sends them: three ENC_STATE, DAQ_A, DAQ_B
ANSWERS = b"".join(b"t%03X%d%s\r" % (fid, len(data), data.hex().upper().encode()) for fid, data in (
    (0x181, b"\x11\x22\x33\x44"), (0x182, b"\x55\x66\x77\x08"), (0x183, b"\xaa\xbb\xcc\xdd"),
    (0x284, bytes(range(6)) + b"\xf6"), (0x384, bytes(range(16, 22)) + b"\xe6")))


@pytest.fixture
def pty_pair():
    master, slave = os.openpty()
    name = os.ttyname(slave)
    yield master, name
    os.close(master)
    os.close(slave)


def _open(interface, name, master):
    bus = can.Bus(interface=interface, channel=name, bitrate=1_000_000, sleep_after_open=0)
    os.read(master, 4096)  # the set-up commands (bitrate, open) the driver wrote
    return bus


def _fields(msg):
    return msg.arbitration_id, bytes(msg.data), msg.dlc, msg.is_extended_id, msg.is_remote_frame


def test_one_read_takes_every_line_waiting_and_decodes_as_the_stock_driver(pty_pair):
    master, name = pty_pair
    ours = _open("uarm-slcan", name, master)
    try:
        assert isinstance(ours, SlcanBus)
        os.write(master, ANSWERS)
        got = [ours.recv(1.0) for _ in range(5)]
        assert ours.reads == 1  # the stock driver: one pyserial read per byte
        assert ours.recv(0.0) is None  # nothing left: a non-blocking poll says so
    finally:
        ours.shutdown()
    stock = _open("slcan", name, master)
    try:
        os.write(master, ANSWERS)
        want = [stock.recv(1.0) for _ in range(5)]
    finally:
        stock.shutdown()
    assert [_fields(m) for m in got] == [_fields(m) for m in want]
    assert [m.arbitration_id for m in got] == [0x181, 0x182, 0x183, 0x284, 0x384]


def test_a_line_split_across_reads_and_an_error_bell(pty_pair):
    master, name = pty_pair
    bus = _open("uarm-slcan", name, master)
    try:
        os.write(master, b"t18")
        assert bus.recv(0.0) is None  # half a line is kept, not returned
        os.write(master, b"14DEADBEEF\r\at7001" + b"05\r")
        msg = bus.recv(1.0)
        assert _fields(msg) == (0x181, bytes.fromhex("DEADBEEF"), 4, False, False)
        heartbeat = bus.recv(1.0)  # the bell (an adapter's refusal) is a line of its own, skipped
        assert heartbeat.arbitration_id == 0x700 and bytes(heartbeat.data) == b"\x05"
    finally:
        bus.shutdown()


def test_a_configured_slcan_bus_opens_ours_while_python_can_reads_bytewise(pty_pair):
    master, name = pty_pair
    transport = CanTransport.open(CanBusConfig(interface="slcan", channel=name,
                                               options={"sleep_after_open": 0}))
    try:
        assert isinstance(transport._bus, SlcanBus) == (can.__version__ == "4.6.1")
    finally:
        transport.close()


START_TIMEOUT_S = 60.0


def test_the_hal_at_1khz_over_slcan_across_processes(tmp_path):
    """Lockstep: each cycle waits for its frames (a state), so the run is the same on any machine; what it
    shows is the driver taking a cycle's answers in a few reads, not one a byte."""
    code = ("import argparse, sys; from rig.cli import sim_serve; p = argparse.ArgumentParser();"
            " sim_serve.add_arguments(p); sys.exit(sim_serve.run(p.parse_args(sys.argv[1:])))")
    proc = subprocess.Popen([sys.executable, "-c", code, "--attach", "slcan", "--watchdog", "sync"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL)
    try:
        text, end = "", time.monotonic() + START_TIMEOUT_S
        while "# running" not in text:
            line = proc.stdout.readline().decode()  # sim-serve flushes each line it prints
            assert line and time.monotonic() < end, f"sim-serve did not start: {text}"
            text += line
        keys = yaml.safe_load("\n".join(ln for ln in text.splitlines()
                                        if not ln.startswith(("#", "sim-serve", "connect"))))
        data = yaml.safe_load(DEFAULT_CONFIG.read_text(encoding="utf-8"))
        data["bus"].update(keys["bus"])
        cfg = config_from_dict(data, "slcan host")
        assert cfg.timing.rate_hz == 1000.0
        cycles = 300
        with Rig(cfg, open_transport(cfg), clock=LockstepClock(cfg.timing)) as rig:
            bus = rig.transport._bus
            assert isinstance(bus, SlcanBus)
            rig.configure()
            rig.activate()
            for k in range(cycles):
                state = rig.cycle()
                assert state.complete, (k, state.missing)
                rig.write([0.0, 0.0, 0.0])
            rig.deactivate()
            received = rig.transport.stats["received"]
        assert received >= 5 * cycles
        assert bus.reads < received  # several lines a read; the stock driver needs ~25 reads a frame
    finally:
        proc.terminate()
        proc.communicate(timeout=20)
