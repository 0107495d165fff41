"""The virtual attachment answers inside the host's send: no thread hand-off; a failure fails that send."""

from __future__ import annotations

import can
import pytest

from firmware_protocol import codec
from firmware_protocol.codec import messages as M
from rig.loading import load_config
from sim_backend.attach.virtual import virtual_sim
from sim_backend.errors import SimError


def _host(channel: str) -> can.BusABC:
    return can.Bus(interface="virtual", channel=channel, receive_own_messages=False)


def test_state_frames_are_queued_before_send_returns():
    cfg = load_config()
    with virtual_sim(cfg, seed=0, channel="inline-sync") as sim:
        host = _host("inline-sync")
        try:
            for cmd in (codec.NmtCommand.ENABLE, codec.NmtCommand.BRAKE_OFF):
                host.send(can.Message(arbitration_id=0, data=codec.encode(M.NMT(cmd, 0))[1],
                                      is_extended_id=False))
            while host.recv(0.0) is not None:  # heartbeats answering the NMT commands
                pass
            fid, data = codec.encode(M.SYNC(counter=5))
            host.send(can.Message(arbitration_id=fid, data=data, is_extended_id=False))
            got = []
            msg = host.recv(0.0)  # no waiting: the answer must already be there
            while msg is not None:
                got.append(codec.decode(msg.arbitration_id, bytes(msg.data)))
                msg = host.recv(0.0)
        finally:
            host.shutdown()
        got = [m for m in got if type(m).__name__ != "HEARTBEAT"]  # the idle thread's may slip in
        names = [type(m).__name__ for m in got]
        assert names == ["ENC_STATE", "ENC_STATE", "ENC_STATE", "DAQ_A", "DAQ_B"]
        assert {m.counter for m in got} == {5}
        assert sim.rig.syncs == 1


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
        with virtual_sim(cfg, seed=0, channel="inline-fail") as sim:
            def broken(*args, **kwargs):
                raise RuntimeError("broken node")

            monkeypatch.setattr(sim.rig, "handle", broken)
            host = _host("inline-fail")
            try:
                fid, data = codec.encode(M.SYNC(counter=0))
                sync = can.Message(arbitration_id=fid, data=data, is_extended_id=False)
                # the nodes run inside this send, so it fails here; and so does every later frame
                sends = [_error(lambda: host.send(sync)) for _ in range(2)]
                answer = host.recv(0.0)
                checked = _error(sim.check)
            finally:
                host.shutdown()
    assert all(e is not None and "RuntimeError: broken node" in e for e in sends), sends
    assert answer is None  # nothing answered the SYNC
    assert checked is not None and "RuntimeError: broken node" in checked
