"""The fault matrix: one run of the experiment per fault kind on the simulated rig.

Each run asserts: the check that trips, within how many cycles of the fault's first effect; the safe
state as the drives received it (the last three frames they heard: zero torque, brake on, disable); the
stop line naming the check and what failed; and a samples file with every cycle completed before the trip.
The nodes answer host cycle k at simulated time (k + 1) period, so a fault that first acts at t is seen
by host cycle round(t / period) - 1.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from firmware_protocol.codec import encode, messages
from rig.experiment.runner import run_experiment
from rig.loading import with_faults
from rig.runlog import RunFolder, read_samples

AFTER = 0.2  # s of simulated time: the faults start once the run is well under way
DURATION = 0.8  # s: long enough for the slowest detection (a lost heartbeat, ~0.45 s)


def _run(cfg, faults, tmp_path, duration=DURATION, controller="nom"):
    faulty = with_faults(cfg, faults)
    return run_experiment(faulty, controller=controller, backend="sim", out=tmp_path, exact_out=True,
                          duration=duration)


def _onset(sim, kind, period):
    first = sim.rig.faults.rule_for(kind).first_t
    assert first is not None, f"the {kind} fault never acted"
    return round(first / period) - 1


def _bounds(cfg, kind):
    """(check, fewest, most) cycles from the fault's first effect to the trip, and why."""
    s = cfg.safety
    hb_every = round(cfg.timing.heartbeat_period_s * cfg.timing.rate_hz)
    return {
        # frames: the first miss counts 1, the N-th miss in a row trips
        "missing": ("frames_missing", s.missing_cycles - 1, s.missing_cycles - 1),
        # the last heartbeat seen may be one period before the first one lost
        "heartbeat": ("heartbeat_lost", 1, round(s.heartbeat_timeout_s * cfg.timing.rate_hz) + hb_every + 1),
        "limit": (None, 0, 0),  # a limit check sees the bad value in the cycle that carries it
        # the fault cycle repeats the code of the cycle before: that one is the run's first
        "stuck": ("sensor_frozen", s.frozen_cycles - 2, s.frozen_cycles - 1),
    }[kind]


CASES = [
    # id, fault, detection kind, check, what the stop line must name
    ("drop_node", "drop:node=joint2,after={a}", "missing", "frames_missing", "joint2/ENC_STATE"),
    ("delay", "delay:node=joint1,frame=ENC_STATE,cycles=3,after={a}", "missing", "frames_missing",
     "joint1/ENC_STATE"),
    ("silent", "silent:node=daq,after={a}", "missing", "frames_missing", "daq/DAQ_A"),
    ("heartbeat", "drop:node=joint3,frame=HEARTBEAT,after={a}", "heartbeat", "heartbeat_lost", "joint3"),
    ("encoder_jump", "encoder_jump:node=joint1,counts=60000,after={a}", "limit", "joint_position", "joint1"),
    ("sensor_stuck", "sensor_stuck:channel=4,after={a}", "stuck", "sensor_frozen", "F4"),
    ("sensor_saturated", "sensor_saturated:channel=3,after={a}", "limit", "sensor_saturated", "F3"),
    ("drive_fault", "drive_fault:node=joint2,code=overcurrent,after={a}", "limit", "node_fault", "joint2"),
    ("estop", "estop:node=daq,source=button,after={a}", "limit", "estop_frame", "daq (node 4)"),
]


@pytest.mark.parametrize("case, fault, kind, check, named", CASES, ids=[c[0] for c in CASES])
def test_fault_is_detected_in_time_and_stops_the_rig_safely(run_cfg, tmp_path, captured_sim, safe_state,
                                                            case, fault, kind, check, named):
    result = _run(run_cfg, [fault.format(a=AFTER)], tmp_path)
    (sim,) = captured_sim
    stop = result.stop
    assert not stop.ok and stop.check == check, stop.line()
    _, fewest, most = _bounds(run_cfg, kind)
    onset = _onset(sim, fault.split(":")[0], run_cfg.timing.period)
    assert fewest <= stop.cycle - onset <= most, (onset, stop.line())
    reached, tail = safe_state(sim)
    assert reached, tail
    saved = json.loads((result.folder / RunFolder.STOP).read_text())
    assert saved["check"] == check and saved["cycle"] == stop.cycle and named in saved["message"]
    assert f"check {check}" in saved["message"] and f"cycle {stop.cycle}" in saved["message"]
    cols = read_samples(result.folder / RunFolder.SAMPLES)
    np.testing.assert_array_equal(cols["cycle"], np.arange(stop.cycle))  # every cycle before the trip
    assert result.cycles == stop.cycle


def test_bus_off_is_detected_and_the_drives_watchdog_makes_them_safe(run_cfg, tmp_path, captured_sim):
    result = _run(run_cfg, [f"bus_off:after={AFTER}"], tmp_path)
    (sim,) = captured_sim
    stop = result.stop
    onset = _onset(sim, "bus_off", run_cfg.timing.period)
    assert stop.check == "frames_missing" and stop.cycle - onset == run_cfg.safety.missing_cycles - 1
    heard = list(sim.rig.faults.received)
    assert all(t < AFTER for t, _, _ in heard)  # the host's safe-state frames never got through
    # Simulated time runs on SYNC; let the drives' own clocks run on for their watchdog time.
    periods = max(j.watchdog_periods for j in sim.rig.joints)
    for k in range(periods):
        sim.rig.handle(*encode(messages.SYNC(counter=k % 16)))
    for joint in sim.rig.joints:
        assert joint.watchdog_tripped and joint.brake and joint.torque == 0.0 and not joint.enabled
    cols = read_samples(result.folder / RunFolder.SAMPLES)
    assert len(cols["cycle"]) == stop.cycle


def test_a_whole_run_with_one_percent_of_frames_dropped_completes(run_cfg, tmp_path, captured_sim):
    """N = 5 misses of one frame in a row are needed to trip: at 1 % that is 1e-10 a frame and cycle."""
    result = _run(run_cfg, ["drop:rate=0.01"], tmp_path, duration=run_cfg.task.trajectory.duration,
                  controller="fs1")
    (sim,) = captured_sim
    assert result.stop.ok, result.stop.line()
    counts = sim.rig.faults.counts
    dropped_state = sum(counts[f"dropped {name}"] for name in ("ENC_STATE", "DAQ_A", "DAQ_B"))
    n_frames = 5 * result.cycles
    assert 0.005 * n_frames < counts["dropped"] < 0.02 * n_frames  # about 1 % of what the nodes sent
    assert result.metrics["missing_frames"] == dropped_state  # every state frame dropped was counted


@pytest.mark.parametrize("fault", ["duplicate:rate=1", "reorder:rate=1"])
def test_duplicates_and_reordering_are_tolerated(run_cfg, tmp_path, captured_sim, fault):
    result = _run(run_cfg, [fault], tmp_path, duration=0.3)
    (sim,) = captured_sim
    assert result.stop.ok, result.stop.line()
    cols = read_samples(result.folder / RunFolder.SAMPLES)
    assert np.all(cols["wrench_valid"] == 1.0) and np.all(np.isfinite(cols["q1"]))  # every frame fresh
    assert sim.rig.faults.counts["duplicated" if fault.startswith("dup") else "reordered"] > 0
