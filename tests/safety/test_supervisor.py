"""Each check trips in the cycle its limit is crossed, names itself, and latches the safe command (zero)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rig.devices.node import EstopRecord, FaultRecord
from rig.safety import CHECKS, Supervisor
from rig.sensor.equations import axis_ranges

N = 3
TAU = np.array([0.1, -0.2, 0.05])  # N·m, inside the 1.0 N·m safety clamp


@pytest.fixture
def sup(cfg):
    return Supervisor(cfg)


def test_a_healthy_cycle_passes_the_command_through(sup, make_state):
    assert sup.check(make_state(), dq=np.zeros(N), qd=np.full(N, 0.1), tau=TAU) is None
    np.testing.assert_array_equal(sup.tau, TAU)
    assert sup.clamps == [0, 0, 0]


def test_torque_is_clamped_at_the_safety_limit_and_counted(sup, make_state, cfg):
    tau = np.array([1.7, -3.0, 0.5])
    assert sup.check(make_state(), tau=tau) is None
    lim = cfg.safety.torque_limits
    np.testing.assert_array_equal(sup.tau, [lim[0], -lim[1], 0.5])
    assert sup.clamps == [1, 1, 0]
    sup.check(make_state(1), tau=tau)
    assert sup.clamps == [2, 2, 0]


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_non_finite_command_trips_and_zero_is_sent(sup, make_state, bad):
    sup.check(make_state(0), tau=TAU)
    trip = sup.check(make_state(1), tau=np.array([0.1, bad, 0.0]))
    assert trip.check == "torque_command" and "joint2" in trip.reason and trip.cycle == 1
    np.testing.assert_array_equal(sup.tau, 0.0)


def test_joint_position_beyond_either_limit(cfg, make_state):
    lo, hi = cfg.joints[2].position_limits
    for q3, limit, side in ((hi + 1e-6, hi, "above"), (lo - 1e-6, lo, "below")):
        trip = Supervisor(cfg).check(make_state(7, q=np.array([0.0, 0.0, q3])))
        assert (trip.check, trip.value, trip.limit, trip.cycle) == ("joint_position", q3, limit, 7)
        assert f"joint3 position {side}" in trip.reason
    at_limit = make_state(q=np.array([0.0, 0.0, hi]))
    assert Supervisor(cfg).check(at_limit) is None  # the limit itself is allowed


def test_joint_velocity_limit(sup, make_state, cfg):
    vmax = cfg.joints[0].velocity_limit
    assert sup.check(make_state(0), dq=np.array([-vmax, 0.0, 0.0])) is None
    trip = sup.check(make_state(1), dq=np.array([-vmax - 0.01, 0.0, 0.0]))
    assert trip.check == "joint_velocity" and trip.value == pytest.approx(vmax + 0.01) and trip.limit == vmax


def _narrow_joint2(cfg):
    """joint2 with a narrower range and a lower speed limit than joint1: one value can trip only joint2."""
    joints = list(cfg.joints)
    joints[1] = joints[1].model_copy(update={"position_limits_deg": (-100.0, 100.0), "velocity_limit": 2.0})
    return cfg.model_copy(update={"joints": tuple(joints)})


def test_a_trip_names_the_joint_that_crossed_even_when_another_has_the_same_value(cfg, make_state):
    narrow = _narrow_joint2(cfg)
    q = math.radians(120.0)  # inside joint1's +-150 deg, beyond joint2's +-100 deg
    trip = Supervisor(narrow).check(make_state(q=np.array([q, q, 0.0])))
    assert trip.check == "joint_position" and "joint2 position above" in trip.reason
    trip = Supervisor(narrow).check(make_state(), dq=np.array([2.5, 2.5, 0.0]))  # joint1 3.0, joint2 2.0
    assert trip.check == "joint_velocity" and "joint2 |dq|" in trip.reason


def test_a_force_trip_names_the_axis_that_crossed_even_when_another_has_the_same_value(cfg, make_state):
    fx_top, fy_top = (cfg.safety.force_fraction * r
                      for r in axis_ranges(cfg.sensor.d1, cfg.sensor.d2, cfg.sensor.cell_range)[:2])
    v = (fx_top + fy_top) / 2  # inside Fx's limit (39.7 N), beyond Fy's (26.5 N)
    trip = Supervisor(cfg).check(make_state(wrench=np.array([v, v, 0.0, 0.0, 0.0, 0.0])))
    assert trip.check == "force_limit" and "|Fy|" in trip.reason and trip.limit == pytest.approx(fy_top)


@pytest.mark.parametrize("axis", range(6))
def test_each_wrench_axis_trips_at_its_fraction_of_the_sensor_range(cfg, make_state, axis):
    top = axis_ranges(cfg.sensor.d1, cfg.sensor.d2, cfg.sensor.cell_range)[axis] * cfg.safety.force_fraction
    w = np.zeros(6)
    w[axis] = -top * 1.001
    trip = Supervisor(cfg).check(make_state(wrench=w))
    assert trip.check == "force_limit" and trip.limit == pytest.approx(top) and trip.value == pytest.approx(
        top * 1.001)


def test_a_saturated_channel_trips_even_at_small_wrench(sup, make_state):
    sat = np.zeros(6, dtype=bool)
    sat[4] = True
    trip = sup.check(make_state(saturated=sat, wrench_valid=False))
    assert trip.check == "sensor_saturated" and "F5" in trip.reason


@pytest.mark.parametrize("axis, index", [(0, 0), (5, 1)])
def test_constraint_force_and_moment(cfg, make_state, axis, index):
    limit = cfg.safety.constraint_force_limits[index]
    w = np.zeros(6)
    w[axis] = limit * 1.01
    trip = Supervisor(cfg).check(make_state(wrench=w))
    assert trip.check == "constraint_force" and trip.limit == limit


def test_tracking_error(sup, make_state, cfg):
    limit = math.radians(cfg.safety.tracking_error_limit_deg)
    q = np.array([0.1, 0.1, 0.1])
    assert sup.check(make_state(0, q=q), qd=q - limit * 0.99) is None
    trip = sup.check(make_state(1, q=q), qd=q + np.array([0.0, limit * 1.01, 0.0]))
    assert trip.check == "tracking_error" and "joint2" in trip.reason
    assert trip.value == pytest.approx(limit * 1.01) and trip.limit == pytest.approx(limit)


def test_missing_frame_trips_at_exactly_n_consecutive_cycles(sup, make_state, cfg):
    n = cfg.safety.missing_cycles
    for k in range(n - 1):  # silent from the start: counted from the first cycle
        assert sup.check(make_state(k, missing=("joint2/ENC_STATE",))) is None
    trip = sup.check(make_state(n - 1, missing=("joint2/ENC_STATE",)))
    assert (trip.check, trip.value, trip.limit, trip.cycle) == ("frames_missing", n, n, n - 1)
    assert "joint2/ENC_STATE missing" in trip.reason


def test_late_first_answers_do_not_count_until_the_first_complete_cycle(sup, make_state, cfg):
    """A host that has just activated sees the nodes' first answers late (a stale copy in the next
    cycle): a node starting up, not a blind loop. After the first complete cycle the usual count."""
    n = cfg.safety.missing_cycles
    for k in range(3 * n):  # more than missing_cycles, all before any complete cycle
        assert sup.check(make_state(k, missing=("daq/DAQ_A",), stale=("daq/DAQ_A",))) is None
    assert sup.check(make_state(3 * n)) is None
    late = {"missing": ("daq/DAQ_A",), "stale": ("daq/DAQ_A",)}
    for k in range(3 * n + 1, 4 * n):
        assert sup.check(make_state(k, **late)) is None
    assert sup.check(make_state(4 * n, **late)).check == "frames_missing"


def test_no_complete_cycle_within_the_heartbeat_timeout_of_activation_trips(sup, make_state, cfg):
    bound = math.ceil(cfg.safety.heartbeat_timeout_s * cfg.timing.rate_hz)  # the silence a node may keep
    late = {"missing": ("joint1/ENC_STATE",), "stale": ("joint1/ENC_STATE",)}
    for k in range(bound - 1):
        assert sup.check(make_state(k, **late)) is None
    trip = sup.check(make_state(bound - 1, **late))
    assert trip.check == "frames_missing" and "no complete cycle" in trip.reason
    assert (trip.value, trip.limit) == (bound, bound)


def test_misses_of_different_frames_or_with_a_gap_do_not_add_up(sup, make_state, cfg):
    n = cfg.safety.missing_cycles
    k = 0
    for _ in range(10):
        for name in ("joint1/ENC_STATE", "daq/DAQ_A"):  # alternating: each frame misses one cycle in two
            assert sup.check(make_state(k, missing=(name,))) is None
            k += 1
    for _ in range(n - 1):
        assert sup.check(make_state(k, missing=("daq/DAQ_B",))) is None
        k += 1
    assert sup.check(make_state(k)) is None  # one good cycle resets the run
    k += 1
    for _ in range(n - 1):
        assert sup.check(make_state(k, missing=("daq/DAQ_B",))) is None
        k += 1
    delayed = make_state(k, missing=("daq/DAQ_B",), stale=("daq/DAQ_B",))
    reason = sup.check(delayed).reason
    assert reason == f"daq/DAQ_B missing for {n} consecutive cycles (stale copies came instead)"


def test_a_stale_copy_beside_the_fresh_frame_blinds_nothing(sup, make_state, cfg):
    for k in range(3 * cfg.safety.missing_cycles):  # a late duplicate every cycle, the fresh one too
        assert sup.check(make_state(k, stale=("daq/DAQ_B",))) is None


def test_heartbeat_timeout(sup, make_state, cfg):
    timeout = cfg.safety.heartbeat_timeout_s
    assert sup.check(make_state(0, nodes={"daq": {"heartbeat_age": timeout}})) is None
    trip = sup.check(make_state(1, nodes={"daq": {"heartbeat_age": timeout + 1e-3}}))
    assert trip.check == "heartbeat_lost" and "daq (node 4)" in trip.reason and trip.limit == timeout


def test_fault_frame_and_fault_status_bits(cfg, make_state):
    record = FaultRecord(node="joint1", node_id=1, code=1, detail=20, state=3, t=0.5)
    trip = Supervisor(cfg).check(make_state(faults=(record,)))
    assert trip.check == "node_fault" and "joint1 (node 1) fault" in trip.reason and trip.value == 1
    trip = Supervisor(cfg).check(make_state(nodes={"joint3": {"watchdog": True}}))
    assert trip.check == "node_fault" and "joint3 (node 3) tripped its watchdog" in trip.reason
    trip = Supervisor(cfg).check(make_state(nodes={"daq": {"fault": True}}))
    assert trip.check == "node_fault" and "daq" in trip.reason


def _with_safety(cfg, **update):
    return cfg.model_copy(update={"safety": cfg.safety.model_copy(update=update)})


def test_consecutive_overruns(make_state, cfg):
    sup = Supervisor(_with_safety(cfg, overrun_window=(100, 100)))  # only the consecutive check can trip
    n = cfg.safety.overrun_cycles
    overruns = 0
    for k in range(20):  # every other cycle late: never n in a row
        overruns += int(k % 2 == 0)
        assert sup.check(make_state(k, overruns=overruns)) is None
    for j in range(n):
        overruns += 1
        trip = sup.check(make_state(20 + j, overruns=overruns))
    assert trip.check == "loop_overrun" and trip.value == n and trip.cycle == 20 + n - 1


def test_every_other_cycle_late_trips_the_overrun_window(sup, make_state, cfg):
    """The pattern a 1.5 ms loop at 1 kHz makes: never two late in a row, so only M of N catches it."""
    m, n = cfg.safety.overrun_window
    overruns, trip, k = 0, None, 0
    while trip is None and k < 4 * n:
        overruns += int(k % 2 == 0)
        trip = sup.check(make_state(k, overruns=overruns))
        k += 1
    assert trip is not None and trip.check == "loop_overrun", "an alternating pattern never tripped"
    assert (trip.value, trip.limit, trip.cycle) == (m, m, 2 * (m - 1))  # the M-th late cycle trips
    assert f"{m} of the last {n} cycles began late" in trip.reason


def test_overruns_spread_wider_than_the_window_never_trip(sup, make_state, cfg):
    m, n = cfg.safety.overrun_window
    gap = n // (m - 1) + 1  # M-1 gaps of this span more than N cycles: never M in a window
    overruns = 0
    for k in range(10 * n):
        late = k % gap == 0
        overruns += int(late)
        assert sup.check(make_state(k, overruns=overruns)) is None, f"cycle {k}"
    assert overruns > m  # more overruns in all than M: the window, not the total, decides


def test_operator_estop_trips_on_the_next_check(sup, make_state):
    assert sup.check(make_state(0)) is None
    sup.request_estop("SIGUSR1")
    trip = sup.check(make_state(1), tau=TAU)
    assert trip.check == "operator_estop" and "SIGUSR1" in trip.reason
    np.testing.assert_array_equal(sup.tau, 0.0)


def test_a_trip_latches_and_the_first_one_is_reported(sup, make_state, cfg):
    q = np.array([10.0, 0.0, 0.0])  # beyond joint1's limit
    first = sup.check(make_state(3, q=q), tau=TAU)
    assert sup.check(make_state(4), tau=TAU) is first
    np.testing.assert_array_equal(sup.tau, 0.0)


def test_the_earliest_check_in_order_wins_a_cycle_with_several(sup, make_state):
    record = FaultRecord(node="joint2", node_id=2, code=2, detail=0, state=3, t=0.0)
    trip = sup.check(make_state(q=np.full(N, 10.0), faults=(record,)), tau=np.full(N, math.nan))
    assert trip.check == "node_fault"


def test_every_reported_check_is_documented():
    assert list(CHECKS)[:2] == ["operator_estop", "estop_frame"]
    assert all(CHECKS.values())


def test_trip_maps_onto_the_stop_reason(sup, make_state):
    trip = sup.check(make_state(12, q=np.array([0.0, 3.0, 0.0])))
    stop = trip.stop_reason()
    assert not stop.ok and (stop.check, stop.value, stop.limit, stop.cycle, stop.t) == (
        "joint_position", 3.0, trip.limit, 12, trip.t)
    line = trip.line()
    for part in ("joint2 position above", "check joint_position", "value 3", "limit 2.61799", "cycle 12",
                 "t = 0.0120 s"):
        assert part in line


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False, min_value=-1e6, max_value=1e6),
                min_size=N, max_size=N))
def test_whatever_the_controller_asks_the_command_stays_within_the_clamp(cfg, make_state, tau):
    sup = Supervisor(cfg)
    assert sup.check(make_state(), tau=np.array(tau)) is None
    assert np.all(np.abs(sup.tau) <= np.array(cfg.safety.torque_limits))
    inside = np.abs(tau) <= np.array(cfg.safety.torque_limits)
    np.testing.assert_array_equal(np.asarray(sup.tau)[inside], np.array(tau)[inside])


def test_an_asserted_estop_frame_trips_a_released_one_does_not(cfg, make_state):
    released = EstopRecord(node="daq", node_id=4, asserted=False, source=1, t=0.2)
    assert Supervisor(cfg).check(make_state(estops=(released,))) is None
    pressed = EstopRecord(node="joint3", node_id=3, asserted=True, source=2, t=0.2)
    trip = Supervisor(cfg).check(make_state(5, estops=(released, pressed)))
    assert trip.check == "estop_frame" and "joint3 (node 3) asserted ESTOP" in trip.reason and trip.cycle == 5


def test_a_channel_whose_code_stops_moving_is_stuck(cfg, make_state):
    n = cfg.safety.frozen_cycles
    sup = Supervisor(cfg)
    stuck = np.array([5, 100, 200, 300, 400, 500], dtype=np.int64)
    for k in range(n - 1):  # channel 1 moves, the others hold: channel 2 is the first to reach n
        codes = stuck.copy()
        codes[0] = k
        assert sup.check(make_state(k, daq_counts=codes)) is None, k
    trip = sup.check(make_state(n - 1, daq_counts=stuck))
    assert trip.check == "sensor_frozen" and "F2 stuck at code 100" in trip.reason and trip.value == n


def test_held_codes_of_a_missing_daq_frame_are_not_a_stuck_channel(cfg, make_state):
    sup = Supervisor(cfg)
    held = make_state(0).daq_counts
    for k in range(cfg.safety.frozen_cycles + 5):  # the HAL holds the last codes; wrench_valid is False
        state = make_state(k, daq_counts=held, wrench_valid=False, missing=("daq/DAQ_A",) if k % 2 else ())
        assert sup.check(state) is None, k


def test_the_stuck_check_can_be_turned_off(cfg, make_state):
    off = cfg.model_copy(update={"safety": cfg.safety.model_copy(update={"frozen_cycles": None})})
    sup = Supervisor(off)
    same = make_state(0).daq_counts
    assert all(sup.check(make_state(k, daq_counts=same)) is None for k in range(200))
