"""The joint nodes frame by frame: SYNC answers, torque commands, the watchdog, NMT, the brake, encoders."""

import math

import numpy as np

from firmware_protocol import codec
from firmware_protocol.catalogue import CATALOGUE

NmtCommand, NodeState, FaultCode = codec.NmtCommand, codec.NodeState, codec.FaultCode
COUNT_BITS = CATALOGUE.spec("ENC_STATE").signal("count").length


def of(frames, name):
    return [f for f in frames if type(f).__name__ == name]


def test_sync_is_answered_by_every_node_with_its_counter_in_id_order(host, cfg):
    h = host()
    h.boot()
    for k in range(20):
        out = h.sync()
        assert [type(f).__name__ for f in out] == ["ENC_STATE"] * 3 + ["DAQ_A", "DAQ_B"]
        assert [f.node for f in out] == [j.node_id for j in cfg.joints] + [cfg.sensor.node_id] * 2
        assert all(f.counter == k % 16 for f in out)


def test_encoder_counts_are_the_floor_of_the_true_angle_over_the_count_step(host, cfg):
    h = host()
    h.activate()
    for k in range(300):  # torques that move every joint along the rule
        out = h.cycle([0.3 * math.sin(0.02 * k), 0.2, -0.2])
        q = h.rig.plant.state.q
        for i, frame in enumerate(of(out, "ENC_STATE")):
            enc = cfg.joints[i].encoder
            step = 2.0 * math.pi / (enc.counts_per_rev * enc.gear_ratio)  # rad per count
            expected = math.floor((q[i] - enc.zero_offset) / (enc.sign * step))
            half = 1 << (COUNT_BITS - 1)
            assert frame.count == (expected + half) % (1 << COUNT_BITS) - half  # the low 24 bits, signed


def test_a_fresh_torque_is_applied_with_the_plants_constant_error_and_clamped_at_the_limit(host, cfg):
    h = host()
    h.activate()
    h.sync()
    h.torque([0.05, -3.0, 3.0])  # slots 2 and 3 beyond the 2 N·m drives (the wire carries ±3.2767)
    h.sync()
    limit = [j.motor.torque_limit for j in cfg.joints]
    gain = 1.0 + np.array(cfg.plant.torque_constant_error)
    applied = h.rig.plant.state.tau_applied
    # the wire quantises to 0.1 mN·m; the plant multiplies by (1 + err)
    np.testing.assert_allclose(applied, gain * [0.05, -limit[1], limit[2]], atol=1e-4 * 1.1)
    assert [j.counters.clamped for j in h.rig.joints] == [0, 1, 1]


def test_a_torque_with_a_stale_counter_is_ignored_and_counted(host):
    h = host()
    h.activate()
    h.sync()
    h.torque([0.1, 0.1, 0.1])
    h.sync()
    h.torque([0.5, 0.5, 0.5], counter=(h.k - 1) % 16)  # answers the previous SYNC: too late
    h.sync()
    held = h.rig.plant.state.tau_applied / (1.0 + np.array(h.rig.cfg.plant.torque_constant_error))
    np.testing.assert_allclose(held, [0.1, 0.1, 0.1], atol=1e-9)
    assert [j.counters.stale for j in h.rig.joints] == [1, 1, 1]
    assert h.rig.counters["stale_torque"] == 1


def test_a_torque_before_any_sync_is_stale(host):
    h = host()
    h.activate()
    h.torque([0.1, 0.1, 0.1], counter=0)
    assert [j.counters.stale for j in h.rig.joints] == [1, 1, 1]
    assert all(j.torque == 0.0 for j in h.rig.joints)


def test_watchdog_trips_after_its_time_in_sync_periods_zero_torque_brake_fault(host, cfg):
    h = host()
    h.activate()
    h.cycle([0.2, 0.2, 0.2])
    periods = round(cfg.joints[0].motor.watchdog_s * cfg.timing.rate_hz)  # 20 at 20 ms and 1 kHz
    for _ in range(periods - 1):
        out = h.sync()
        assert not of(out, "FAULT")
        assert all(f.enabled and not f.fault for f in of(out, "ENC_STATE"))
    out = h.sync()
    faults = of(out, "FAULT")
    assert [(f.node, f.fault_code, f.detail, f.node_state) for f in faults] == [
        (j.node_id, FaultCode.WATCHDOG, periods, NodeState.FAULT) for j in cfg.joints
    ]
    beats = [(f.node, f.state) for f in of(out, "HEARTBEAT")]
    assert beats == [(j.node_id, NodeState.FAULT) for j in cfg.joints]
    for f in of(out, "ENC_STATE"):
        assert (f.enabled, f.brake_engaged, f.fault, f.watchdog_tripped) == (False, True, True, True)
    assert all(j.torque == 0.0 for j in h.rig.joints)
    h.sync()
    q_held = h.rig.plant.state.q.copy()
    for _ in range(5):
        h.sync()
        assert np.array_equal(h.rig.plant.state.q, q_held)  # the brakes hold the arm
        assert np.all(h.rig.plant.state.dq == 0.0)


def test_commands_every_cycle_keep_the_watchdog_quiet(host):
    h = host()
    h.activate()
    for _ in range(200):
        out = h.cycle([0.05, 0.0, 0.0])
        assert not of(out, "FAULT")
    assert all(j.state == NodeState.OPERATIONAL for j in h.rig.joints)


def test_a_braked_drive_refuses_torque_and_the_arm_stays_while_time_goes_on(host, cfg):
    h = host()
    h.boot()
    h.nmt(NmtCommand.ENABLE)  # enabled, brake still on
    q0 = h.rig.plant.state.q.copy()
    for _ in range(30):
        out = h.cycle([0.5, 0.5, 0.5])
        assert not of(out, "FAULT")  # no watchdog while the brake holds the arm
    assert np.array_equal(h.rig.plant.state.q, q0)
    assert math.isclose(h.rig.plant.state.t, 30 * cfg.timing.period, rel_tol=1e-12)
    assert [j.counters.refused for j in h.rig.joints] == [30, 30, 30]
    h.nmt(NmtCommand.BRAKE_OFF, target=cfg.joints[0].node_id)
    h.cycle([0.5, 0.5, 0.5])
    h.sync()
    assert np.array_equal(h.rig.plant.state.q, q0)  # joints 2 and 3 still braked: the arm has one DOF


def test_nmt_state_machine_and_its_heartbeats(host, cfg):
    h = host()
    boot = h.boot()
    ids = [j.node_id for j in cfg.joints] + [cfg.sensor.node_id]
    assert [(f.node, f.state, f.counter) for f in boot] == [
        (n, s, c) for n in ids for s, c in ((NodeState.BOOT, 0), (NodeState.READY, 1))
    ]
    out = h.nmt(NmtCommand.ENABLE)
    assert [(f.node, f.state) for f in out] == [(n, NodeState.OPERATIONAL) for n in ids]
    assert h.nmt(NmtCommand.ENABLE) == []  # no state change, no heartbeat
    assert h.nmt(NmtCommand.BRAKE_OFF) == []  # the brake is a status bit, not a state
    assert all(not f.brake_engaged and f.enabled for f in of(h.sync(), "ENC_STATE"))
    j2 = cfg.joints[1].node_id
    out = h.nmt(NmtCommand.DISABLE, target=j2)
    assert [(f.node, f.state) for f in out] == [(j2, NodeState.READY)]
    states = {f.node: (f.enabled, f.brake_engaged) for f in of(h.sync(), "ENC_STATE")}
    assert states[j2] == (False, False) and states[cfg.joints[0].node_id] == (True, False)
    out = h.nmt(NmtCommand.BRAKE_ON)
    assert out == [] and all(f.brake_engaged for f in of(h.sync(), "ENC_STATE"))
    assert h.rig.daq.nmt_refused == 2  # brake_off and brake_on are not the DAQ's


def test_fault_is_left_by_clear_fault_or_reset_and_refuses_enable_and_brake_off(host, cfg):
    h = host()
    h.activate()
    h.sync()
    for _ in range(round(cfg.joints[0].motor.watchdog_s * cfg.timing.rate_hz)):
        h.sync()
    j1 = cfg.joints[0].node_id
    assert h.nmt(NmtCommand.ENABLE, target=j1) == []
    assert h.nmt(NmtCommand.BRAKE_OFF, target=j1) == []
    assert h.rig.joints[0].counters.nmt_refused == 2
    out = h.nmt(NmtCommand.CLEAR_FAULT, target=j1)
    assert [(f.node, f.state) for f in out] == [(j1, NodeState.READY)]
    enc = of(h.sync(), "ENC_STATE")[0]
    assert (enc.fault, enc.watchdog_tripped, enc.brake_engaged, enc.enabled) == (False, False, True, False)
    out = h.nmt(NmtCommand.RESET)  # the others leave fault through a reset: boot, then ready
    assert [(f.node, f.state) for f in out if f.node == cfg.joints[1].node_id] == [
        (cfg.joints[1].node_id, NodeState.BOOT), (cfg.joints[1].node_id, NodeState.READY)
    ]
    assert all(j.state == NodeState.READY and not j.watchdog_tripped for j in h.rig.joints)


def test_an_nmt_for_a_node_that_is_not_here_changes_nothing(host):
    h = host()
    h.boot()
    assert h.nmt(NmtCommand.ENABLE, target=17) == []
    assert h.rig.counters["nmt_other_node"] == 1
    assert all(j.state == NodeState.READY for j in h.rig.joints)


def test_status_bits_are_in_the_catalogues_enc_state_order():
    from sim_backend.nodes.joint import JointNode

    # SimRig builds ENC_STATE positionally: node, count, the status bits, counter
    assert codec.messages.ENC_STATE._fields == ("node", "count", *JointNode.STATUS_FIELDS, "counter")


def test_the_heartbeat_counter_wraps_at_its_signals_raw_range(cfg):
    from sim_backend.nodes.joint import DriveParameters, JointNode

    node = JointNode(DriveParameters.from_config(cfg.joints[0], cfg.timing.period))
    top = CATALOGUE.spec("HEARTBEAT").signal("counter").raw_max  # 255: 8 bits
    seen = [node.next_heartbeat_counter() for _ in range(top + 2)]
    assert seen[0] == 0 and seen[top] == top and seen[top + 1] == 0  # a gap shows, a wrap does not
    codec.encode(codec.messages.HEARTBEAT(node.node_id, 0, seen[top], 1))  # the top value is on the wire
