"""Each fault kind at the SimRig level, frame by frame through the codec: what goes out, what the nodes hear.

A tiny host drives the SimRig directly (SYNC, then a zero TORQUE_CMD with the same counter), so every
answer is the one of a known cycle. The nodes answer host cycle k at simulated time t = (k + 1) period.
"""

import math

import numpy as np
import pytest

from firmware_protocol.codec import FaultCode, NmtCommand, decode, encode, messages
from rig.loading import load_config, with_faults
from rig.sensor.channels import ChannelScale
from sim_backend.nodes.joint import wire_count
from sim_backend.simrig import SimRig

M = messages
BASE = load_config()
PERIOD = BASE.timing.period


class Host:
    def __init__(self, faults: list[str], seed: int = 3) -> None:
        self.cfg = with_faults(BASE, faults)
        self.rig = SimRig(self.cfg, seed=seed)
        self.rig.boot()
        for cmd in (NmtCommand.ENABLE, NmtCommand.BRAKE_OFF):
            self.rig.handle(*encode(M.NMT(command=cmd, target_node=0)))
        self.k = 0

    def cycle(self, tau=(0.0, 0.0, 0.0)) -> list:
        counter = self.k % 16
        out = [decode(*f) for f in self.rig.handle(*encode(M.SYNC(counter=counter)))]
        self.rig.handle(*encode(M.TORQUE_CMD(torque_1=tau[0], torque_2=tau[1], torque_3=tau[2],
                                             counter=counter)))
        self.k += 1
        return out

    def run(self, n: int) -> list[list]:
        return [self.cycle() for _ in range(n)]


def kinds(batch, name=None, node=None):
    return [m for m in batch if (name is None or type(m).__name__ == name)
            and (node is None or getattr(m, "node", None) == node)]


def test_without_faults_the_injector_only_records_what_the_nodes_heard():
    plain, host = SimRig(BASE, seed=3, outgoing=lambda t, f: f), Host([])
    plain.boot()
    for cmd in (NmtCommand.ENABLE, NmtCommand.BRAKE_OFF):
        plain.handle(*encode(M.NMT(command=cmd, target_node=0)))
    for k in range(30):
        sync = encode(M.SYNC(counter=k % 16))
        assert host.rig.handle(*sync) == plain.handle(*sync)
    heard = [decode(fid, data) for _, fid, data in host.rig.faults.received]
    assert [type(m).__name__ for m in heard] == ["NMT", "NMT"] + ["SYNC"] * 30
    assert not host.rig.faults.counts


def test_drop_all_frames_of_one_node_after_t():
    host = Host(["drop:node=joint2,after=0.010"])
    batches = host.run(20)
    for k, batch in enumerate(batches):
        expected = 1 if (k + 1) * PERIOD < 0.010 - 1e-12 else 0
        assert len(kinds(batch, "ENC_STATE", 2)) == expected, k
        assert len(kinds(batch, "ENC_STATE", 1)) == 1
    assert host.rig.faults.rule_for("drop").first_t == pytest.approx(0.010)


def test_drop_rate_is_seeded_and_about_right():
    rate, n = 0.2, 600
    runs = [Host([f"drop:rate={rate},frame=ENC_STATE"], seed=s).run(n) for s in (5, 5, 6)]
    lost = [[3 - len(kinds(b, "ENC_STATE")) for b in run] for run in runs]
    assert lost[0] == lost[1] and lost[0] != lost[2]  # one seed, one fault sequence
    frac = sum(lost[0]) / (3 * n)
    sigma = math.sqrt(rate * (1 - rate) / (3 * n))  # binomial spread of the observed fraction
    assert abs(frac - rate) < 4 * sigma


def test_dropping_torque_commands_towards_the_drives_trips_their_watchdog():
    host = Host(["drop:frame=TORQUE_CMD,direction=to_nodes"])
    periods = host.rig.joints[0].watchdog_periods
    batches = host.run(periods + 2)
    faults = [(k, m) for k, b in enumerate(batches) for m in kinds(b, "FAULT")]
    assert {m.node for _, m in faults} == {1, 2, 3}
    assert {m.fault_code for _, m in faults} == {FaultCode.WATCHDOG}
    assert faults[0][0] == periods - 1  # the watchdog's own count of SYNC periods
    heard = {decode(fid, d).__class__.__name__ for _, fid, d in host.rig.faults.received}
    assert "TORQUE_CMD" not in heard


def test_delay_makes_frames_arrive_stale():
    host = Host(["delay:node=joint1,frame=ENC_STATE,cycles=2"])
    batches = host.run(8)
    for k, batch in enumerate(batches):
        late = kinds(batch, "ENC_STATE", 1)
        assert [m.counter for m in late] == ([] if k < 2 else [(k - 2) % 16])


def test_duplicate_sends_a_frame_twice():
    host = Host(["duplicate:frame=DAQ_B,until=0.003"])
    batches = host.run(5)
    assert [len(kinds(b, "DAQ_B")) for b in batches] == [2, 2, 1, 1, 1]


def test_reorder_reverses_the_marked_frames_of_an_answer():
    host = Host(["reorder:frame=ENC_STATE"])
    batch = host.cycle()
    assert [m.node for m in kinds(batch, "ENC_STATE")] == [3, 2, 1]
    assert type(batch[-1]).__name__ == "DAQ_B"  # unmarked frames keep their place


def test_a_silent_node_sends_nothing_not_even_heartbeats():
    host = Host(["silent:node=daq,after=0.005"])
    every = host.rig.heartbeat_every
    batches = host.run(2 * every)
    late = [m for b in batches[5:] for m in b if getattr(m, "node", None) == 4]
    early = [m for b in batches[:4] for m in b if getattr(m, "node", None) == 4]
    assert late == [] and len(early) == 8
    assert len([m for b in batches for m in kinds(b, "HEARTBEAT", 1)]) == 2  # the others still beat


def test_encoder_jump_adds_its_counts_from_the_onset_on():
    jump = 40_000
    ref, hurt = Host([]), Host([f"encoder_jump:node=joint3,counts={jump},after=0.004"])
    for k in range(10):
        a, b = kinds(ref.cycle(), "ENC_STATE", 3)[0], kinds(hurt.cycle(), "ENC_STATE", 3)[0]
        shift = jump if (k + 1) * PERIOD >= 0.004 - 1e-12 else 0
        assert b.count == wire_count(a.count + shift), k


def test_a_stuck_channel_repeats_its_last_code():
    host = Host(["sensor_stuck:channel=2,after=0.004"])
    codes = [kinds(b, "DAQ_A")[0].ch_2 for b in host.run(12)]
    assert len(set(codes[3:])) == 1 and codes[3] == codes[2]
    assert len(set(codes[:3])) > 1  # noise (12 counts rms) moves a live channel: ChannelScale of the config


def test_a_saturated_channel_sits_at_its_rail_with_the_flag():
    host = Host(["sensor_saturated:channel=5,sign=-1,after=0.003"])
    scale = ChannelScale.from_config(BASE.sensor)
    frames = [kinds(b, "DAQ_B")[0] for b in host.run(4)]
    assert [f.sat_5 for f in frames] == [False, False, True, True]
    assert frames[3].ch_5 == scale.min_count


def test_drive_fault_at_t_brakes_that_drive_and_says_why():
    host = Host(["drive_fault:node=joint2,after=0.003,code=overcurrent"])
    batches = host.run(6)
    faults = [(k, m) for k, b in enumerate(batches) for m in kinds(b, "FAULT")]
    assert [(k, m.node, m.fault_code) for k, m in faults] == [(2, 2, FaultCode.OVERCURRENT)]
    status = kinds(batches[3], "ENC_STATE", 2)[0]
    assert status.fault and status.brake_engaged and not status.enabled
    joint = host.rig.joints[1]
    assert joint.torque == 0.0 and joint.brake


def test_bus_off_delivers_nothing_either_way_and_the_watchdog_still_stops_the_drives():
    host = Host(["bus_off:after=0.005"])
    periods = host.rig.joints[0].watchdog_periods
    batches = [host.cycle(tau=(0.05, 0.0, 0.0)) for _ in range(4 + periods + 2)]
    assert all(b for b in batches[:4]) and all(b == [] for b in batches[4:])
    heard = [(t, decode(fid, d)) for t, fid, d in host.rig.faults.received]
    assert all(t < 0.005 for t, _ in heard)  # after the onset not one frame reached a node
    assert sum(type(m).__name__ == "TORQUE_CMD" for _, m in heard) == 4
    for joint in host.rig.joints:  # their own watchdog (a local clock: the lost SYNCs) made them safe
        assert joint.brake and joint.torque == 0.0 and joint.watchdog_tripped


def test_a_lost_sync_passes_unanswered_but_time_goes_on():
    host = Host(["drop:frame=SYNC,direction=to_nodes,after=0.002,until=0.004"])
    answers = [len(b) for b in host.run(5)]
    assert answers == [5, 5, 0, 0, 5]
    assert host.rig.t == pytest.approx(5 * PERIOD)


def test_estop_is_asserted_once_by_its_node():
    host = Host(["estop:node=joint1,after=0.002,source=limit_switch"])
    stops = [(k, m) for k, b in enumerate(host.run(6)) for m in kinds(b, "ESTOP")]
    assert len(stops) == 1
    k, m = stops[0]
    assert k == 1 and m.node == 1 and m.asserted and m.source.name == "LIMIT_SWITCH"


def test_the_injector_leaves_the_plant_truth_alone():
    a, b = Host([]), Host(["sensor_saturated:channel=1", "encoder_jump:node=joint1,counts=9"])
    for _ in range(20):
        a.cycle(tau=(0.02, 0.0, 0.0))
        b.cycle(tau=(0.02, 0.0, 0.0))
    np.testing.assert_array_equal(a.rig.plant.state.q, b.rig.plant.state.q)


def test_corruption_flips_bytes_at_its_rate_seeded_and_not_before_the_cycle_runs():
    rate, data = 0.05, bytes(range(256)) * 40
    hosts = [Host([f"corrupt:rate={rate}"], seed=s) for s in (8, 8, 9)]
    assert hosts[0].rig.faults.corrupt(0.0, data) == data  # configure/activate: wall-clock traffic, untouched
    out = [h.rig.faults.corrupt(0.5, data) for h in hosts]
    assert out[0] == out[1] and out[0] != out[2]
    flipped = sum(a != b for a, b in zip(out[0], data, strict=True))
    sigma = math.sqrt(rate * (1 - rate) * len(data))  # binomial spread of the number flipped
    assert abs(flipped - rate * len(data)) < 4 * sigma
