"""The simulated rig powers up as the hardware does: incremental counts from zero at plant.power_up, a
boot count in every heartbeat, and a power cycle that loses the counts and counts one more boot."""

import math

import pytest

from firmware_protocol import codec, cores
from rig.model.rule_pose import pose_at
from sim_backend.simrig import SimRig

M = codec.messages
CORES = ["python"] + ([] if cores.choose("sim") is None else ["compiled"])
COUNTS_PER_RAD = 98304 / (2 * math.pi)  # the default encoder: 4096 counts x 24 gear ratio a joint turn


def _heartbeats(frames) -> list:
    return [m for m in (codec.decode(f, d) for f, d in frames) if type(m) is M.HEARTBEAT]


def _counts(rig: SimRig, k: int) -> list[int]:
    out = [codec.decode(f, d) for f, d in rig.handle(*codec.encode(M.SYNC(counter=k % 16)))]
    return [m.count for m in out if type(m) is M.ENC_STATE]


@pytest.mark.parametrize("core", CORES)
def test_counts_start_at_zero_where_the_arm_powers_up(make_cfg, core):
    cfg = make_cfg({"plant.power_up": "end"})
    rig = SimRig(cfg, core=core)
    assert rig.core.startswith(core)
    end = pose_at(cfg, "end")
    assert rig.plant.state.q[0] == pytest.approx(end[0], abs=1e-12)  # at the end, not the start
    beats = _heartbeats(rig.boot())
    assert beats and all(b.boot == 1 for b in beats)  # the first power-up
    assert _counts(rig, 0) == [0, 0, 0]  # braked at rest: every drive counts from 0 where it woke


@pytest.mark.parametrize("core", CORES)
def test_a_power_cycle_loses_the_counts_and_counts_a_boot(make_cfg, core):
    cfg = make_cfg({})  # the factory state: counts absolute through the config's zero offsets
    rig = SimRig(cfg, core=core)
    assert {b.boot for b in _heartbeats(rig.boot())} == {0}  # 0: absolute counts, no homing needed
    rig.place("end")  # moved by hand, braked: the counts follow the angle
    end = pose_at(cfg, "end")
    absolute = _counts(rig, 0)
    assert [abs(c - q * COUNTS_PER_RAD) <= 1 for c, q in zip(absolute, end, strict=True)] == [True] * 3
    beats = _heartbeats(rig.power_cycle())
    assert {b.boot for b in beats} == {1} and rig.boot_count == 1  # now counting from where it woke
    assert {b.state for b in beats} == {codec.NodeState.BOOT, codec.NodeState.READY}
    assert _counts(rig, 1) == [0, 0, 0]  # the same pose, counted from zero now
    periodic = [codec.decode(f, d) for k in range(2, 200) for f, d in
                rig.handle(*codec.encode(M.SYNC(counter=k % 16)))]
    assert {m.boot for m in periodic if type(m) is M.HEARTBEAT} == {1}  # the SYNC cycle's heartbeats too
