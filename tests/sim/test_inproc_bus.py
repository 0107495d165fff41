"""The `uarm-sim` python-can interface: the nodes answer inside the host's send; stock python-can tools
open it by name; a failure of the nodes fails that send and every later one."""

from __future__ import annotations

import time

import can
import pytest

from firmware_protocol import codec
from firmware_protocol.codec import messages as M
from rig.loading import load_config
from sim_backend.attach.inproc import inproc_sim
from sim_backend.errors import SimError


def _frame(message) -> can.Message:
    fid, data = codec.encode(message)
    return can.Message(arbitration_id=fid, data=data, is_extended_id=False)


def _drain(bus: can.BusABC) -> list:
    out = []
    msg = bus.recv(0.0)
    while msg is not None:
        out.append(codec.decode(msg.arbitration_id, bytes(msg.data)))
        msg = bus.recv(0.0)
    return out


def test_the_interface_is_registered_with_python_can():
    assert "uarm-sim" in can.interfaces.BACKENDS  # the entry point in pyproject.toml, read by python-can
    bus = can.Bus(interface="uarm-sim", channel="registry-check")
    try:
        boot = _drain(bus)  # a channel nobody set up gets a rig of the default config, booting
        assert {type(m).__name__ for m in boot} == {"HEARTBEAT"}
        cfg = load_config()
        assert {m.node for m in boot} == {j.node_id for j in cfg.joints} | {cfg.sensor.node_id}
    finally:
        bus.shutdown()


def test_state_frames_are_queued_before_send_returns():
    cfg = load_config()
    with inproc_sim(cfg, seed=0, channel="inline-sync") as sim:
        host = can.Bus(interface="uarm-sim", channel="inline-sync")
        try:
            for cmd in (codec.NmtCommand.ENABLE, codec.NmtCommand.BRAKE_OFF):
                host.send(_frame(M.NMT(cmd, 0)))
            _drain(host)  # boot heartbeats and those answering the NMT commands
            host.send(_frame(M.SYNC(counter=5)))
            got = _drain(host)  # recv(0): no waiting, the answer must already be there
        finally:
            host.shutdown()
        names = [type(m).__name__ for m in got]
        assert names == ["ENC_STATE", "ENC_STATE", "ENC_STATE", "DAQ_A", "DAQ_B"]  # arbitration order
        assert {m.counter for m in got} == {5}
        assert sim.rig.syncs == 1


def test_a_second_bus_on_the_channel_hears_the_host_and_the_nodes():
    """As on a real bus: a listen-only logger (python-can's own Printer/BufferedReader) sees every frame."""
    cfg = load_config()
    with inproc_sim(cfg, seed=0, channel="inline-listen"):
        host = can.Bus(interface="uarm-sim", channel="inline-listen")
        listener = can.Bus(interface="uarm-sim", channel="inline-listen")
        reader = can.BufferedReader()
        try:
            _drain(listener)
            host.send(_frame(M.SYNC(counter=1)))
            msg = listener.recv(0.0)
            while msg is not None:
                reader.on_message_received(msg)
                msg = listener.recv(0.0)
        finally:
            host.shutdown()
            listener.shutdown()
        heard = []
        while (m := reader.get_message(0.0)) is not None:
            heard.append(codec.decode(m.arbitration_id, bytes(m.data)))
        assert [type(m).__name__ for m in heard] == ["SYNC", "ENC_STATE", "ENC_STATE", "ENC_STATE",
                                                     "DAQ_A", "DAQ_B"]


def test_recv_waits_only_while_idle_heartbeats_can_still_come():
    cfg = load_config()
    with inproc_sim(cfg, seed=0, channel="inline-idle") as sim:
        host = can.Bus(interface="uarm-sim", channel="inline-idle")
        try:
            _drain(host)
            host.send(_frame(M.SYNC(counter=0)))
            _drain(host)
            start = time.monotonic()
            assert host.recv(0.05) is None  # SYNC-driven: the nodes send nothing of their own
            # idle (no SYNC for a heartbeat period): a heartbeat comes within about one period
            beat = host.recv(10 * sim.rig.heartbeat_period_s)
            waited = time.monotonic() - start
        finally:
            host.shutdown()
        assert beat is not None
        assert type(codec.decode(beat.arbitration_id, bytes(beat.data))).__name__ == "HEARTBEAT"
        assert waited < 5 * sim.rig.heartbeat_period_s  # a loaded machine may wake late; never the full wait


def _error(call) -> str | None:
    try:
        call()
    except SimError as exc:
        return str(exc)
    return None


def test_a_failing_node_fails_the_hosts_send_at_once_and_again_on_stop(monkeypatch):
    cfg = load_config()
    # Results are kept and asserted after the block: the error stop() raises on exit would mask a failed
    # assertion inside it.
    with pytest.raises(SimError, match="RuntimeError: broken node"):  # stop() still raises it on exit
        with inproc_sim(cfg, seed=0, channel="inline-fail") as sim:
            def broken(*args, **kwargs):
                raise RuntimeError("broken node")

            monkeypatch.setattr(sim.rig, "handle", broken)
            host = can.Bus(interface="uarm-sim", channel="inline-fail")
            try:
                _drain(host)
                sync = _frame(M.SYNC(counter=0))
                # the nodes run inside this send, so it fails here; and so does every later frame
                sends = [_error(lambda: host.send(sync)) for _ in range(2)]
                answer = host.recv(0.0)
                checked = _error(sim.check)
            finally:
                host.shutdown()
    assert all(e is not None and "RuntimeError: broken node" in e for e in sends), sends
    assert answer is None  # nothing answered the SYNC
    assert checked is not None and "RuntimeError: broken node" in checked


def test_the_failure_is_python_cans_own_error_type_for_other_tools(monkeypatch):
    cfg = load_config()
    with pytest.raises(SimError), inproc_sim(cfg, seed=0, channel="inline-fail-type") as sim:
        monkeypatch.setattr(sim.rig, "handle", lambda *a, **k: 1 / 0)
        host = can.Bus(interface="uarm-sim", channel="inline-fail-type")
        try:
            with pytest.raises(can.CanOperationError, match="ZeroDivisionError"):
                host.send(_frame(M.SYNC(counter=0)))
        finally:
            host.shutdown()


def test_sigterm_inside_the_nodes_handling_stops_the_run_not_the_bus():
    """The run's SIGTERM handler raises Terminated wherever the main thread is, also inside the simulated
    nodes' handling of a frame: it must reach the runner as the operator's stop (stop.json's check
    "sigterm"), not be kept by the channel as a failure of the nodes (a bus error, check None)."""
    import os
    import signal

    from rig.errors import Terminated
    from rig.safety.signals import run_signals

    cfg = load_config()
    with inproc_sim(cfg, seed=0, channel="sigterm-inside") as sim, run_signals():
        host = can.Bus(interface="uarm-sim", channel="sigterm-inside")
        try:
            _drain(host)
            before = sim.rig.incoming

            def deliver(t: float, frame_id: int, data: bytes) -> bool:  # a real signal, mid-handling
                sim.rig.incoming = before
                os.kill(os.getpid(), signal.SIGTERM)
                return True

            sim.rig.incoming = deliver
            with pytest.raises(Terminated):
                host.send(_frame(M.SYNC(counter=1)))
            host.send(_frame(M.SYNC(counter=2)))  # not failed (a failed channel fails every later send)
            assert [m.counter for m in _drain(host) if type(m).__name__ == "ENC_STATE"] == [2, 2, 2]
        finally:
            host.shutdown()
