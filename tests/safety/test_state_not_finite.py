"""A state that is not finite blinds every limit check (NaN fails each comparison): a run of such cycles is a
named trip, `state_not_finite`, at exactly safety.state_not_finite_cycles, and never a quiet skip."""

import math

import numpy as np
import pytest

from rig.safety import Supervisor

N = 3


@pytest.fixture
def limit(cfg) -> int:
    return cfg.safety.state_not_finite_cycles


@pytest.mark.parametrize(("field", "index", "name"), [("q", 1, "joint2 q"), ("wrench", 5, "Mz")])
def test_a_nan_q_or_wrench_trips_at_exactly_n_cycles(cfg, make_state, limit, field, index, name):
    bad = math.nan
    sup = Supervisor(cfg)
    size = N if field == "q" else 6
    values = np.zeros(size) if field == "wrench" else np.full(size, 0.1)
    values[index] = bad
    for k in range(limit - 1):  # the loop calls check_state without dq: there is nothing to estimate
        assert sup.check_state(make_state(k, **{field: values})) is None, k
    trip = sup.check_state(make_state(limit - 1, **{field: values}))
    assert (trip.check, trip.value, trip.limit, trip.cycle) == ("state_not_finite", limit, limit, limit - 1)
    assert trip.reason.startswith(f"{name} is {bad!r}: not finite for {limit} consecutive cycles")
    np.testing.assert_array_equal(sup.tau, 0.0)  # latched: the safe command from now on


@pytest.mark.parametrize("bad", [math.inf, -math.inf])
def test_an_infinite_value_is_beyond_its_limit_at_once(cfg, make_state, bad):
    trip = Supervisor(cfg).check_state(make_state(0, q=np.array([0.1, bad, 0.1])))
    assert trip.check == "joint_position" and "joint2" in trip.reason
    trip = Supervisor(cfg).check_state(make_state(0, wrench=np.array([0.0, 0.0, 0.0, 0.0, 0.0, bad])))
    assert trip.check == "force_limit" and "Mz" in trip.reason


def test_a_non_finite_velocity_estimate_counts_too(cfg, make_state, limit):
    sup = Supervisor(cfg)
    dq = np.array([0.0, 0.0, math.nan])
    trips = [sup.check_state(make_state(k), dq) for k in range(limit)]
    assert trips[:-1] == [None] * (limit - 1)
    assert trips[-1].check == "state_not_finite" and trips[-1].reason.startswith("joint3 dq is nan")


def test_one_finite_cycle_restarts_the_count(cfg, make_state, limit):
    sup = Supervisor(cfg)
    nan_q = np.array([math.nan, 0.0, 0.0])
    for k in range(3 * limit):  # limit - 1 bad cycles, then a good one, over and over: never a trip
        state = make_state(k) if k % limit == limit - 1 else make_state(k, q=nan_q)
        assert sup.check_state(state) is None, k


def test_the_other_checks_still_see_the_finite_part_of_the_state(cfg, make_state):
    """A NaN q must not hide a wrench beyond its limit: the checks after the count still run."""
    sup = Supervisor(cfg)
    wrench = np.zeros(6)
    wrench[0] = 1e3  # N, far beyond Fx's limit
    trip = sup.check_state(make_state(0, q=np.full(N, math.nan), wrench=wrench))
    assert trip.check == "force_limit" and "Fx" in trip.reason


def test_a_missing_frame_is_named_before_the_nan_it_leaves(cfg, make_state):
    """A frame lost after the start leaves its value held, or NaN if it never came; state_not_finite_cycles
    >= missing_cycles, so the trip says which frame is missing rather than that q is NaN."""
    assert cfg.safety.state_not_finite_cycles >= cfg.safety.missing_cycles
    sup = Supervisor(cfg)
    assert sup.check_state(make_state(0)) is None  # the first complete cycle
    trip = None
    for k in range(1, cfg.safety.missing_cycles + 1):
        trip = sup.check_state(make_state(k, wrench=np.full(6, math.nan), missing=("daq/DAQ_A",)))
        if trip is not None:
            break
    assert trip.check == "frames_missing" and "daq/DAQ_A" in trip.reason, trip


def test_before_the_first_complete_cycle_nan_is_start_up(cfg, make_state):
    """Until every frame has come once, NaN is 'no reading yet': a node that answers late (a stale copy
    instead of this cycle's) is starting up, which the frame check's start-up bound covers, not
    state_not_finite; a node that does not answer at all trips frames_missing as always."""
    sup = Supervisor(cfg)
    nan_q = np.array([math.nan, 0.0, 0.0])
    late = {"missing": ("joint1/ENC_STATE",), "stale": ("joint1/ENC_STATE",)}
    for k in range(3 * cfg.safety.state_not_finite_cycles):
        assert sup.check_state(make_state(k, q=nan_q, **late)) is None, k
    silent = Supervisor(cfg)
    trips = [silent.check_state(make_state(k, q=nan_q, missing=("joint1/ENC_STATE",)))
             for k in range(cfg.safety.missing_cycles)]
    assert trips[-1].check == "frames_missing"


def test_a_config_whose_count_outlasts_the_drive_watchdog_is_refused(config_error):
    msg = config_error(lambda d: d["safety"].update(state_not_finite_cycles=20))  # 20 ms at 1 kHz
    assert "safety.state_not_finite_cycles: 20 cycles (20 ms) is not shorter than joints.0.motor" in msg
    msg = config_error(lambda d: d["safety"].update(state_not_finite_cycles=4))
    assert "safety.state_not_finite_cycles: 4 is below safety.missing_cycles = 5" in msg


def test_a_run_whose_wrench_is_nan_stops_on_it_instead_of_completing(cfg, tmp_path, limit):
    """The issue's case end to end: a NaN zero offset (which the loader now refuses, so it is put in past
    validation here) made every wrench NaN; the run must stop with the named trip, not report success."""
    from rig.experiment.runner import run_experiment

    sensor = cfg.sensor.model_copy(update={"zero_offsets": (math.nan, 0.0, 0.0, 0.0, 0.0, 0.0)})
    blind = cfg.model_copy(update={"sensor": sensor})
    result = run_experiment(blind, controller="nom", out=tmp_path, duration=0.1)
    assert not result.stop.ok and result.stop.check == "state_not_finite", result.stop
    assert result.stop.reason.startswith("Fx is nan")
    assert result.cycles == limit - 1  # the cycles before the trip were logged; the tripping one is not
