"""Simulated drives fail safe on their own in `rig sim-serve`: their watchdogs run on the wall clock, as a
real drive's hardware timer does, so a host that dies leaves them braked and disabled (issue 12, item 6)."""

from __future__ import annotations

import copy
import os
import select
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import can
import yaml

from firmware_protocol import codec
from rig.config import DEFAULT_CONFIG
from rig.runlog.export import RECORD
from rig.runlog.record import RecordFollower
from sim_backend.attach.virtual import VirtualAttachment

M = codec.messages
WAIT_S = 60.0  # bound on every wait for another process (a loaded machine: imports, configure)
# A trip is due watchdog_s after the last command; it comes at the first poll after that (a tenth of
# watchdog_s) or later when the scheduler runs the poll thread late. 50 ms is that delay's allowance on a
# loaded 2-core machine: the check is that the trip comes neither early nor after a stall of the poll.
LATE_S = 0.05
WATCHDOG_S = 0.5  # the process test's drive watchdog


def _frames(bus: can.BusABC, seconds: float) -> list:
    out, end = [], time.monotonic() + seconds
    while (left := end - time.monotonic()) > 0:
        msg = bus.recv(left)
        if msg is not None:
            out.append(codec.decode(msg.arbitration_id, bytes(msg.data)))
    return out


def test_a_host_that_stops_commanding_finds_the_drives_braked_within_watchdog_s(cfg):
    """In this process: python-can virtual, a scripted host that runs five cycles and falls silent."""
    channel = f"wall-watchdog-{uuid.uuid4().hex}"
    sim = VirtualAttachment(cfg, seed=0, channel=channel)
    watchdog = sim.watch_wall_clock()
    bus = can.Bus(interface="virtual", channel=channel)
    try:
        sim.start()
        for command in (codec.NmtCommand.ENABLE, codec.NmtCommand.BRAKE_OFF):
            bus.send(can.Message(arbitration_id=codec.encode(M.NMT(command=command, target_node=0))[0],
                                 data=codec.encode(M.NMT(command=command, target_node=0))[1],
                                 is_extended_id=False))
        for k in range(5):
            for msg in (M.SYNC(counter=k), M.TORQUE_CMD(0.1, 0.1, 0.1, counter=k)):
                fid, data = codec.encode(msg)
                bus.send(can.Message(arbitration_id=fid, data=data, is_extended_id=False))
        _until_driving(sim)  # live: operational, brake released, the commands handled by the poll thread
        limit = max(j.motor.watchdog_s for j in cfg.joints)
        seen = _frames(bus, limit + 0.5)  # no SYNC, no command: only the wall clock can act
        sim.check()
        with sim.lock:
            joints = [(j.brake, j.enabled, j.watchdog_tripped, j.torque) for j in sim.rig.joints]
            trips = list(watchdog.trips)
    finally:
        bus.shutdown()
        sim.stop()
    assert joints == [(True, False, True, 0.0)] * cfg.n_joints
    assert sorted(t.node_id for t in trips) == [j.node_id for j in cfg.joints]
    for trip, joint in zip(sorted(trips, key=lambda t: t.node_id), cfg.joints, strict=True):
        assert joint.motor.watchdog_s <= trip.age_s <= joint.motor.watchdog_s + LATE_S, trip
    faults = [m for m in seen if type(m).__name__ == "FAULT"]
    assert sorted(f.node for f in faults) == [j.node_id for j in cfg.joints]
    assert all(f.fault_code == codec.FaultCode.WATCHDOG for f in faults)


def _until_driving(sim, timeout: float = 10.0) -> None:
    """Wait (bounded) until the attachment's thread has handled the NMT commands: every drive live."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        with sim.lock:
            if all(j.drives for j in sim.rig.joints):
                return
        time.sleep(0.001)
    raise AssertionError(f"the drives were not live within {timeout} s")


def test_lockstep_keeps_simulated_time(cfg):
    """Without watch_wall_clock (rig run's embedded sim) a pause of the host trips nothing: deterministic."""
    channel = f"wall-watchdog-off-{uuid.uuid4().hex}"
    sim = VirtualAttachment(cfg, seed=0, channel=channel)
    bus = can.Bus(interface="virtual", channel=channel)
    try:
        sim.start()
        for command in (codec.NmtCommand.ENABLE, codec.NmtCommand.BRAKE_OFF):
            fid, data = codec.encode(M.NMT(command=command, target_node=0))
            bus.send(can.Message(arbitration_id=fid, data=data, is_extended_id=False))
        _until_driving(sim)
        time.sleep(3 * max(j.motor.watchdog_s for j in cfg.joints))
        with sim.lock:
            assert all(j.drives for j in sim.rig.joints)
    finally:
        bus.shutdown()
        sim.stop()


def _read_line(proc: subprocess.Popen, buf: list[bytes], prefix: str, timeout: float) -> str:
    fd, end = proc.stdout.fileno(), time.monotonic() + timeout
    while True:
        text = b"".join(buf).decode(errors="replace")
        for line in text.splitlines():
            if line.startswith(prefix):
                return line
        left = end - time.monotonic()
        assert left > 0 and proc.poll() is None, f"no {prefix!r} line in {timeout} s: {text}"
        if select.select([fd], [], [], min(left, 0.5))[0]:
            buf.append(os.read(fd, 65536))


def test_sigkill_of_a_backend_rig_host_leaves_the_drives_braked_and_disabled(tmp_path):
    """`rig sim-serve --attach slcan` and `rig run --backend rig` in processes of their own; SIGKILL the host
    mid-run: the drives' own watchdogs brake and disable them within watchdog_s (the server says so with
    the age of each one's last command). A new host then meets the rig at power-up (--fresh-per-host makes
    its nodes anew for each host): braked and disabled, with no fault latched from the last one's life."""
    data = yaml.safe_load(DEFAULT_CONFIG.read_text(encoding="utf-8"))
    # 50 Hz, 0.5 s watchdogs and 10 late cycles allowed: a wall-clock host across processes on a loaded
    # 2-core machine keeps that pace (at 100 Hz with 3 it tripped loop_overrun while the suite ran).
    data["timing"]["rate_hz"] = 50.0
    data["safety"].update(overrun_cycles=10, overrun_window=[40, 50])
    for joint in data["joints"]:
        joint["motor"]["watchdog_s"] = WATCHDOG_S
    serve_cfg = tmp_path / "serve.yaml"
    serve_cfg.write_text(yaml.safe_dump(data))
    code = "import sys; from rig.cli import main; sys.exit(main(sys.argv[1:]))"
    server = subprocess.Popen([sys.executable, "-c", code, "sim-serve", "--attach", "slcan", "--config",
                               str(serve_cfg), "--fresh-per-host"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    host = None
    try:
        out: list[bytes] = []
        where = _read_line(server, out, "connect: ", WAIT_S).removeprefix("connect: ")
        _read_line(server, out, "# running", WAIT_S)
        text = b"".join(out).decode()
        block = text.split("# bus keys for a rig config:\n", 1)[1].split("\n# ", 1)[0]
        host_data = copy.deepcopy(data)
        host_data["bus"] = yaml.safe_load(block)["bus"]
        host_cfg = tmp_path / "host.yaml"
        host_cfg.write_text(yaml.safe_dump(host_data))
        host = subprocess.Popen([sys.executable, "-c", code, "run", "--backend", "rig", "--config",
                                 str(host_cfg), "--controller", "nom", "--duration", "30",
                                 "--out", str(tmp_path / "runs")],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL)
        samples = _wait_for_rows(host, tmp_path / "runs", 30)
        host.send_signal(signal.SIGKILL)
        host.communicate(timeout=WAIT_S)
        lines = [_read_line(server, out, f"sim-serve: {j['name']} (node {j['node_id']}) watchdog on the wall "
                                         "clock", WAIT_S) for j in data["joints"]]
        for line in lines:
            age = float(line.split("no valid command for ")[1].split(" s;")[0])
            assert WATCHDOG_S <= age <= WATCHDOG_S + LATE_S, line
        assert all(line.endswith("brake on, disabled") for line in lines)
        status = _status_over_the_pty(where, data)
        # (enabled, brake, fault, watchdog) of every drive
        assert status == {j["node_id"]: (0, 1, 0, 0) for j in data["joints"]}, status
        _read_line(server, out, "sim-serve: host 2 connected: plant and nodes made anew", WAIT_S)
        assert samples.is_file()
    finally:
        if host is not None and host.poll() is None:
            host.kill()
            host.communicate(timeout=WAIT_S)
        server.send_signal(signal.SIGTERM)
        try:
            server.communicate(timeout=WAIT_S)
        except subprocess.TimeoutExpired:
            server.kill()
            server.communicate(timeout=WAIT_S)


def _wait_for_rows(proc: subprocess.Popen, out: Path, rows: int) -> Path:
    """The run's record once it holds more than `rows` committed rows (the host is running)."""
    end = time.monotonic() + WAIT_S
    followers: dict[Path, RecordFollower] = {}
    while time.monotonic() < end:
        assert proc.poll() is None, proc.communicate(timeout=WAIT_S)
        for record in out.glob(f"*/{RECORD}"):
            follower = followers.setdefault(record, RecordFollower(record))
            follower.poll()
            if follower.rows > rows:
                return record
        time.sleep(0.05)
    raise AssertionError(f"the host wrote no {rows} rows within {WAIT_S} s")


def _status_over_the_pty(where: str, data: dict) -> dict[int, tuple[int, int, int, int]]:
    """A SYNC from a new host on the pty: each drive's ENC_STATE status bits (enabled, brake, fault, wd)."""
    bus = can.Bus(interface="slcan", channel=where, bitrate=data["bus"]["can"]["bitrate"], sleep_after_open=0)
    try:
        fid, payload = codec.encode(M.SYNC(counter=0))
        bus.send(can.Message(arbitration_id=fid, data=payload, is_extended_id=False))
        status, end = {}, time.monotonic() + WAIT_S
        while len(status) < len(data["joints"]) and time.monotonic() < end:
            msg = bus.recv(0.5)
            if msg is None:
                continue
            frame = codec.decode(msg.arbitration_id, bytes(msg.data))
            if type(frame).__name__ == "ENC_STATE":
                status[frame.node] = (int(frame.enabled), int(frame.brake_engaged), int(frame.fault),
                                      int(frame.watchdog_tripped))
        return status
    finally:
        bus.shutdown()
