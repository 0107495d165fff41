"""The HAL's lifecycle against a fake rig: configure, activate, cycle, write, deactivate, every exit path."""

import math
import time

import can
import numpy as np
import pytest

from firmware_protocol.codec import FaultCode, NmtCommand, NodeState
from rig.clock import LockstepClock
from rig.errors import RigError
from rig.hal import Rig
from rig.transport import CanTransport

RAD_PER_COUNT = 2 * math.pi / (4096 * 24)  # configs/uarm.yaml: 4096 counts/rev x 24 gear
N_PER_COUNT = (10.0 / 2**15) / (4000.0 * 1.36e-4)  # ADC lsb / (INA gain x cell sensitivity)


def open_rig(cfg):
    return Rig(cfg, CanTransport.open(cfg.bus.can), clock=LockstepClock(cfg.timing))


def test_configure_times_out_naming_each_silent_node_by_name_and_id(fake):
    cfg, _ = fake(silent={2, 4})
    with open_rig(
        cfg.model_copy(update={"timing": cfg.timing.model_copy(update={"configure_timeout_s": 0.3})})
    ) as r:
        with pytest.raises(RigError) as info:
            r.configure()
    msg = str(info.value)
    assert "joint2 (node 2)" in msg and "daq (node 4)" in msg and "0.3 s" in msg
    assert "joint1" not in msg and "joint3" not in msg


def test_activate_clears_faults_enables_and_releases_brakes_node_by_node(rig):
    r, node = rig
    nmt = [(m.command, m.target_node) for m in node.host_frames("NMT")]
    for n in (1, 2, 3):
        sent = [c for c, t in nmt if t == n]
        assert sent == [NmtCommand.CLEAR_FAULT, NmtCommand.ENABLE, NmtCommand.BRAKE_OFF]
    assert [c for c, t in nmt if t == 4] == [NmtCommand.ENABLE]
    assert r.lifecycle == "active"


def test_a_sensor_only_activation_keeps_the_drives_disabled_and_braked_and_refuses_torque(fake):
    cfg, node = fake()
    with open_rig(cfg) as r:
        r.configure()
        r.activate(drives=False)
        nmt = [(m.command, m.target_node) for m in node.host_frames("NMT")]
        for n in (1, 2, 3):  # told explicitly, whatever state they were left in
            assert [c for c, t in nmt if t == n] == [NmtCommand.DISABLE, NmtCommand.BRAKE_ON]
        assert [c for c, t in nmt if t in (0, 4)] == [NmtCommand.ENABLE]  # the DAQ alone, by its id
        assert [node.state[n] for n in (1, 2, 3)] == [NodeState.READY] * 3 and all(node.brake.values())
        node.daq = [1000, 2000, -500, 0, 0, 0]
        state = r.cycle()  # the joints answer SYNC while not operational
        assert state.complete and state.wrench_valid and state.counts.tolist() == [0, 0, 0]
        with pytest.raises(RigError, match="sensor only"):
            r.write(np.zeros(3))
        assert node.host_frames("TORQUE_CMD") == []
        assert not any(s.enabled for s in state.nodes[:3]) and all(s.brake for s in state.nodes[:3])


def test_cycle_returns_one_immutable_state_from_the_frames(rig):
    r, node = rig
    node.counts = [1000, -2000, 98304 // 4]
    node.daq = [1000, 2000, -500, 0, 0, 0]
    s0 = r.cycle()
    s1 = r.cycle()
    assert (s0.cycle, s0.counter, s1.cycle, s1.counter) == (0, 0, 1, 1)
    assert s1.t == pytest.approx(cfg_period(r))  # lockstep: t = k * period
    np.testing.assert_array_equal(s1.counts, [1000, -2000, 98304 // 4])
    np.testing.assert_allclose(s1.q, [1000 * RAD_PER_COUNT, -2000 * RAD_PER_COUNT, math.pi / 2], rtol=1e-12)
    assert s1.wrench[0] == pytest.approx(2500 * N_PER_COUNT)  # eq. (18): Fx = F1 + F2 + F3
    assert s1.wrench[5] == pytest.approx(0.04 * (-2500 * N_PER_COUNT) / 2)  # eq. (20): Mz = d1 (F3 - F2) / 2
    np.testing.assert_allclose(s1.lam, s1.wrench[[0, 5]])
    assert s1.wrench_valid and s1.complete and s1.missing == () and s1.stale == ()
    assert [(s.name, s.state, s.enabled, s.brake) for s in s1.nodes] == [
        ("joint1", NodeState.OPERATIONAL, True, False),
        ("joint2", NodeState.OPERATIONAL, True, False),
        ("joint3", NodeState.OPERATIONAL, True, False),
        ("daq", NodeState.OPERATIONAL, True, False),
    ]
    with pytest.raises(ValueError):
        s1.q[0] = 0.0
    with pytest.raises(AttributeError):
        s1.cycle = 5


def cfg_period(r):
    return r.cfg.timing.period


def test_encoder_rollover_end_to_end_through_the_frame(rig):
    r, node = rig
    width = 1 << 24  # the catalogue's ENC_STATE.count, a signed 24-bit field
    truth = [width // 2 - 30_000 + k * 20_000 for k in range(4)]  # crosses +2^23 -> -2^23 on the wire
    seen = []
    for c in truth:
        node.counts = [((c + width // 2) % width) - width // 2, 0, 0]
        seen.append(r.cycle())
    assert node.counts[0] < 0  # the last one really went over the rollover
    assert [int(s.counts[0]) for s in seen] == truth
    assert seen[-1].q[0] == pytest.approx(truth[-1] * RAD_PER_COUNT, rel=1e-12)


def test_a_saturated_channel_invalidates_the_wrench(rig):
    r, node = rig
    node.daq = [10, 10, 32767, 10, 10, 10]  # channel 3 at the ADC's top code
    s = r.cycle()
    assert s.saturated.tolist() == [False, False, True, False, False, False] and not s.wrench_valid
    node.daq, node.daq_flags = [10] * 6, [False, False, False, False, True, False]  # the node's own flag
    s = r.cycle()
    assert s.saturated.tolist() == [False, False, False, False, True, False] and not s.wrench_valid
    node.daq_flags = [False] * 6
    assert r.cycle().wrench_valid


def test_missing_and_stale_frames_are_named_counted_and_held(fake):
    cfg, node = fake(cfg=None)
    cfg = cfg.model_copy(update={"timing": cfg.timing.model_copy(update={"lockstep_timeout_s": 0.1})})
    with open_rig(cfg) as r:
        r.configure()
        r.activate()
        node.counts = [5, 6, 7]
        first = r.cycle()
        node.counts = [50, 60, 70]
        node.drop = {"DAQ_B"}
        node.counter_offset = {"ENC_STATE:3": -1}  # joint3 answers with the previous counter
        s = r.cycle()
    assert s.missing == ("joint3/ENC_STATE", "daq/DAQ_B") and s.stale == ("joint3/ENC_STATE",)
    assert not s.wrench_valid and not s.complete
    np.testing.assert_array_equal(s.counts, [50, 60, 7])  # joint3 held from the cycle before
    np.testing.assert_array_equal(s.wrench, first.wrench)
    assert (s.totals.missing, s.totals.stale) == (2, 1)


def test_unknown_ids_foreign_nodes_and_wrong_lengths_are_counted_and_ignored(rig):
    r, node = rig
    node.extra = [
        (0x7FF, b"\x00"),  # no message of the catalogue
        (0x709, b"\x02\x00"),  # HEARTBEAT of node 9: not configured
        (0x189, b"\x00\x00\x00\x00"),  # ENC_STATE of node 9
        (0x181, b"\x00\x00\x00"),  # joint1's ENC_STATE, 3 bytes instead of 4
        (0x100, b"\x00" * 7),  # a TORQUE_CMD: host-bound traffic is not ours to act on
    ]
    node.counts = [42, 0, 0]
    peer = can.Bus(interface="virtual", channel=r.cfg.bus.can.channel)
    try:
        peer.send(can.Message(is_error_frame=True, arbitration_id=0x20000004, data=bytes(8)))
        peer.send(can.Message(arbitration_id=0x181, data=bytes(4), is_extended_id=True))
    finally:
        peer.shutdown()
    s = r.cycle()
    assert s.complete and s.counts[0] == 42
    assert (s.totals.unknown, s.totals.bad, s.totals.stale, s.totals.missing) == (4, 1, 0, 0)
    assert s.totals.bus_errors == 2  # the error frame and the 29-bit frame, dropped by the transport


def test_write_sends_one_torque_frame_with_the_cycle_counter(rig):
    r, node = rig
    for _ in range(3):
        r.cycle()
    r.write([0.12345, -2.5, 0.0])
    r.cycle()  # the fake handles frames in order, so the TORQUE_CMD is recorded before this SYNC
    (cmd,) = node.host_frames("TORQUE_CMD")
    assert cmd.counter == 2
    assert (cmd.torque_1, cmd.torque_2, cmd.torque_3) == pytest.approx((0.1234, -2.0, 0.0), abs=1e-9)
    assert r.cycle().totals.torque_clamps == 1


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_a_non_finite_torque_is_an_error_and_is_never_sent(rig, bad):
    r, node = rig
    r.cycle()
    with pytest.raises(RigError, match=r"non-finite torque for joint2 \(node 2\)"):
        r.write([0.1, bad, 0.1])
    r.cycle()
    assert node.host_frames("TORQUE_CMD") == []


def test_faults_are_reported_with_the_state_they_arrive_in(rig):
    r, node = rig
    r.cycle()
    node.fault(2, FaultCode.WATCHDOG, detail=20)
    s = r.cycle()
    (f,) = s.faults
    assert (f.node, f.node_id, f.code, f.detail) == ("joint2", 2, FaultCode.WATCHDOG, 20)
    assert s.nodes[1].last_fault == f and s.nodes[1].fault and s.totals.faults == 1
    assert r.cycle().faults == ()  # reported once, in the cycle that received it


def test_misuse_of_the_lifecycle_is_a_clear_error(fake):
    cfg, _ = fake()
    with open_rig(cfg) as r:
        with pytest.raises(RigError, match=r"cycle\(\) needs the rig active, but it is unconfigured"):
            r.cycle()
        r.configure()
        with pytest.raises(RigError, match=r"write\(\) needs the rig active"):
            r.write([0, 0, 0])
        r.activate()
        with pytest.raises(RigError, match="no cycle has run"):
            r.write([0, 0, 0])
        with pytest.raises(RigError, match=r"expected 3 torques"):
            r.cycle() and r.write([0, 0])


def wait_for(predicate, timeout=2.0):
    """The fake records frames on its own thread: wait (bounded) until it has seen what we sent."""
    end = time.monotonic() + timeout
    while not predicate() and time.monotonic() < end:
        time.sleep(0.005)


def assert_safe_state_sent(node, counter):
    wait_for(lambda: [type(m).__name__ for m in node.received[-3:]] == ["TORQUE_CMD", "NMT", "NMT"])
    torque, brake, disable = node.received[-3:]
    assert (torque.torque_1, torque.torque_2, torque.torque_3, torque.counter) == (0.0, 0.0, 0.0, counter)
    assert (brake.command, brake.target_node) == (NmtCommand.BRAKE_ON, 0)
    assert (disable.command, disable.target_node) == (NmtCommand.DISABLE, 0)


@pytest.mark.parametrize("exc", [RuntimeError("controller blew up"), KeyboardInterrupt()])
def test_an_exception_between_cycles_ends_in_the_safe_state(fake, exc):
    cfg, node = fake()
    with pytest.raises(type(exc)), open_rig(cfg) as r:
        r.configure()
        r.activate()
        for _ in range(4):
            r.cycle()
            r.write([0.5, 0.5, 0.5])
        raise exc
    assert_safe_state_sent(node, counter=3)
    assert r.transport.closed and r.lifecycle == "finalized"
    assert node.state == {1: NodeState.READY, 2: NodeState.READY, 3: NodeState.READY, 4: NodeState.READY}
    assert all(node.brake.values())


def test_deactivate_sends_all_three_even_when_one_fails(fake):
    cfg, node = fake()
    r = open_rig(cfg)
    r.configure()
    r.activate()
    r.cycle()
    real_send = r.transport.send

    def flaky(frame_id, data):
        if frame_id == 0x100:
            raise RigError("bus refused 0x100")
        real_send(frame_id, data)

    r.transport.send = flaky
    with pytest.raises(RigError, match="refused"):
        r.deactivate()
    r.transport.send = real_send
    r.close()
    wait_for(lambda: len(node.host_frames("NMT")) >= 14)  # 10 from activate, 2 + 2 from the two safe states
    nmt = [(m.command, m.target_node) for m in node.host_frames("NMT")]
    assert nmt[-4:-2] == [(NmtCommand.BRAKE_ON, 0), (NmtCommand.DISABLE, 0)]  # then close() sent them again
