"""The SimRig as a whole: heartbeats, bad frames, determinism, and the fault-injection seam."""

import math

from firmware_protocol import codec
from sim_backend.faults import NodeHooks
from sim_backend.simrig import SimRig

M = codec.messages


def names(frames):
    return [type(f).__name__ for f in frames]


def test_heartbeats_every_round_period_times_rate_syncs(host, cfg):
    h = host()
    h.boot()
    every = round(cfg.timing.heartbeat_period_s * cfg.timing.rate_hz)  # 100 SYNCs at 0.1 s and 1 kHz
    beats_at = []
    for k in range(1, 2 * every + 50):
        out = h.sync()
        if "HEARTBEAT" in names(out):
            beats_at.append(k)
            assert sorted(f.node for f in out if type(f).__name__ == "HEARTBEAT") == [1, 2, 3, 4]
    assert beats_at == [every, 2 * every]


def test_wall_clock_heartbeats_only_while_no_sync_flows(make_cfg):
    cfg = make_cfg({"timing.heartbeat_period_s": 0.125})  # a binary fraction: the sums below are exact
    rig = SimRig(cfg)
    p = cfg.timing.heartbeat_period_s
    rig.boot(now_s=10.0)
    assert rig.idle(10.0 + 0.5 * p) == []
    assert len(rig.idle(10.0 + p)) == 4  # one per node
    assert rig.idle(10.0 + 1.5 * p) == []
    rig.handle(*codec.encode(M.SYNC(counter=0)))
    assert rig.idle(10.0 + 2.0 * p) == []  # a SYNC was just seen (this call notes when)
    assert rig.idle(10.0 + 2.9 * p) == []
    beats = [codec.decode(*f) for f in rig.idle(10.0 + 3.0 * p)]
    assert names(beats) == ["HEARTBEAT"] * 4 and [b.counter for b in beats] == [3] * 4  # boot, ready, 1 idle


def test_bad_frames_are_counted_and_ignored(host):
    h = host()
    h.boot()
    rig = h.rig
    assert rig.handle(0x555, b"\x00") == []  # no message uses 0x555
    assert rig.handle(0x080, b"") == []  # SYNC without its byte
    assert rig.handle(0x100, bytes(8)) == []  # TORQUE_CMD one byte long
    assert rig.handle(0x000, b"\x09\x00") == []  # NMT command 9 is not in the table
    assert rig.handle(0x080, b"\x00", is_extended=True) == []
    assert rig.handle(0x080, b"", is_remote=True) == []
    assert rig.handle(*codec.encode(M.HEARTBEAT(9, codec.NodeState.READY, 0, 1))) == []
    assert rig.handle(*codec.encode(M.ESTOP(node=0, asserted=True, source=codec.EstopSource.BUTTON))) == []
    assert dict(rig.counters) == {
        "unknown_id": 1, "bad_length": 2, "bad_value": 1, "extended": 1, "remote": 1, "foreign": 1,
        "estop": 1,
    }
    assert rig.syncs == 0 and all(j.state == codec.NodeState.READY for j in rig.joints)
    assert names(h.sync()) == ["ENC_STATE"] * 3 + ["DAQ_A", "DAQ_B"]  # still answering


def _script(rig):
    h_out = []
    h_out += rig.boot(0.0)
    for command in (codec.NmtCommand.ENABLE, codec.NmtCommand.BRAKE_OFF):
        h_out += rig.handle(*codec.encode(M.NMT(command, 0)))
    for k in range(400):
        h_out += rig.handle(*codec.encode(M.SYNC(counter=k % 16)))
        tau = 0.2 * math.sin(0.01 * k)
        if k < 350:  # then silence: the watchdog trips inside the script
            rig.handle(*codec.encode(M.TORQUE_CMD(tau, 0.1, -tau, k % 16)))
    return h_out


def test_one_seed_gives_the_same_frames_bit_for_bit(cfg):
    first, second = _script(SimRig(cfg, seed=7)), _script(SimRig(cfg, seed=7))
    assert first == second
    assert len(first) > 2000 and any(fid & 0x7F0 == 0x0A0 for fid, _ in first)  # the FAULTs are in it
    other = _script(SimRig(cfg, seed=8))
    assert other != first  # the seed reaches the DAQ's noise
    assert [f for f in other if f[0] & 0x780 == 0x180] == [f for f in first if f[0] & 0x780 == 0x180]


def test_skipping_no_op_hooks_changes_no_frame(cfg):
    class Identity(NodeHooks):  # a subclass: SimRig calls it, as it would a hook that injects a fault
        pass

    idle = SimRig(cfg, seed=7, core="python")  # a FaultInjector with no faults: its hooks are skipped
    assert idle.hardware.cycle_hooks is None
    assert SimRig(cfg, seed=7, hooks=Identity()).hardware.cycle_hooks is not None
    assert _script(idle) == _script(SimRig(cfg, seed=7, hooks=Identity()))


def test_the_outgoing_filter_and_node_hooks_see_every_frame(cfg):
    seen = []

    def drop_daq(t, frames):
        seen.append(t)
        return [f for f in frames if not 0x280 <= f[0] < 0x400]

    class SilentJoint2(NodeHooks):
        def silent(self, t, node_id):
            return node_id == 2

    rig = SimRig(cfg, outgoing=drop_daq, hooks=SilentJoint2())
    boot = rig.boot(0.0)
    assert sorted({codec.decode(*f).node for f in boot}) == [1, 3, 4]
    out = [codec.decode(*f) for f in rig.handle(*codec.encode(M.SYNC(counter=0)))]
    assert [(type(f).__name__, f.node) for f in out] == [("ENC_STATE", 1), ("ENC_STATE", 3)]
    assert seen == [0.0, cfg.timing.period]
