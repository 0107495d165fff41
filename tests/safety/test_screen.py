"""The compiled all-clear screen changes nothing the supervisor decides, and clears what it should.

Every test feeds the screened supervisor and the Python one the same calls (the `both` fixture compares the
trips, `tau`, `clamps` and every counter after each call). That alone would pass a screen that never
clears anything, so the boundary tests also require the screen to clear the cycle at the limit itself
(which the Python lets pass) and not the one a float step beyond it (which the Python trips on): a C
comparison written < instead of <= fails the first, one written the other way fails the second.
"""

from __future__ import annotations

import gc
import math
import weakref

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from firmware_protocol import cores
from rig.devices.node import EstopRecord, FaultRecord
from rig.errors import RigError
from rig.loading import load_config
from rig.safety import Supervisor
from rig.safety.limits import Limits

CFG = load_config()  # the parameters below are named from the default config's limits
LIM = Limits.from_config(CFG)
N = CFG.n_joints
NODES = [j.name for j in CFG.joints] + ["daq"]
ZERO = (0.0,) * N


def up(x: float) -> float:
    return math.nextafter(x, math.inf)


def down(x: float) -> float:
    return math.nextafter(x, -math.inf)


def one(base: float, i: int, v: float, length: int) -> list[float]:
    x = [base] * length
    x[i] = v
    return x


def _bounds() -> dict[str, tuple]:
    """name -> (inputs for a value, the limit, one float step beyond it, the check that trips beyond)."""
    out: dict[str, tuple] = {}
    for i in range(N):
        lo, hi, top = float(LIM.q_low[i]), float(LIM.q_high[i]), float(LIM.dq_max[i])
        q = lambda v, i=i: {"q": np.array(one(0.1, i, v, N))}  # noqa: E731
        dq = lambda v, i=i: {"dq": tuple(one(0.0, i, v, N))}  # noqa: E731
        out[f"q{i + 1}_above"] = (q, hi, up(hi), "joint_position")
        out[f"q{i + 1}_below"] = (q, lo, down(lo), "joint_position")
        out[f"dq{i + 1}_pos"] = (dq, top, up(top), "joint_velocity")
        out[f"dq{i + 1}_neg"] = (dq, -top, down(-top), "joint_velocity")
        track = LIM.tracking_max  # q = 0: q - qd is exactly -qd
        out[f"track{i + 1}_pos"] = (lambda v, i=i: {"q": np.zeros(N), "qd": tuple(one(0.0, i, -v, N))}, track,
                                    up(track), "tracking_error")
        out[f"track{i + 1}_neg"] = (lambda v, i=i: {"q": np.zeros(N), "qd": tuple(one(0.0, i, v, N))}, track,
                                    up(track), "tracking_error")
    for axis in range(6):
        # Fx and Mz meet the constraint limits (below their force limits) first
        top, check = {0: (LIM.fx_max, "constraint_force"), 5: (LIM.mz_max, "constraint_force")}.get(
            axis, (float(LIM.wrench_max[axis]), "force_limit"))
        w = lambda v, a=axis: {"wrench": np.array(one(0.0, a, v, 6))}  # noqa: E731
        out[f"w{axis}_pos"] = (w, top, up(top), check)
        out[f"w{axis}_neg"] = (w, -top, down(-top), check)
    timeout = LIM.heartbeat_timeout
    for name in NODES:
        out[f"heartbeat_{name}"] = (lambda v, name=name: {"nodes": {name: {"heartbeat_age": v}}}, timeout,
                                    up(timeout), "heartbeat_lost")
    return out


BOUNDS = _bounds()
CHECK_ARGS = ("dq", "qd", "tau")


def _cycle(pair, make_state, k: int, spec: dict):
    """One loop cycle of `pair` with the state fields and check inputs of `spec` (dq zero, no qd, a zero
    command unless given)."""
    fields = {key: v for key, v in spec.items() if key not in CHECK_ARGS}
    return pair.cycle(make_state(k, **fields), spec.get("dq", ZERO), spec.get("qd"), spec.get("tau", ZERO))


@pytest.mark.parametrize("case", list(BOUNDS))
def test_the_limit_itself_is_cleared_and_one_step_beyond_it_trips_in_python(cfg, make_state, both, case):
    build, limit, beyond, check = BOUNDS[case]
    pair = both(cfg)
    trip, state_cleared, command_cleared = _cycle(pair, make_state, 0, build(limit))
    assert trip is None and state_cleared and command_cleared, "at the limit: the screen must clear it"
    trip, state_cleared, command_cleared = _cycle(pair, make_state, 1, build(beyond))
    assert trip is not None and trip.check == check, trip
    if check == "tracking_error":  # a command check: the state before it was all clear
        assert state_cleared and not command_cleared
    else:
        assert not state_cleared and command_cleared is None


def test_a_healthy_run_is_cleared_every_cycle_and_the_counters_agree(cfg, make_state, both):
    pair = both(cfg)
    for k in range(300):
        q = np.full(N, 0.1 + 1e-3 * math.sin(k / 7))
        w = np.array([0.5, -0.2, 0.1, 0.0, 0.01, -0.02]) * math.cos(k / 11)
        dq, qd = tuple((0.05 * q).tolist()), tuple((q - 1e-3).tolist())  # the kernel gives floats
        trip = pair.cycle(make_state(k, q=q, wrench=w), dq=dq, qd=qd,
                          tau=(0.2 * math.sin(k / 5), -0.1, 0.05))
        assert trip == (None, True, True), k


def test_signed_zeros_are_cleared_and_a_negative_zero_command_stays_negative(cfg, make_state, both):
    pair = both(cfg)
    state = make_state(0, q=np.array([-0.0, 0.0, -0.0]), wrench=np.full(6, -0.0))
    assert pair.cycle(state, dq=(-0.0,) * N, qd=(0.0,) * N, tau=(-0.0, 0.0, -0.0)) == (None, True, True)
    assert math.copysign(1.0, pair.screened.tau[0]) == -1.0  # both: `both` compares by repr


def test_commands_at_and_beyond_the_clamp_are_clamped_and_counted_alike(cfg, make_state, both):
    pair = both(cfg)
    tops = [float(t) for t in LIM.tau_max]
    values = [(t, -t, up(t), down(-t), 1e300, -1e300, 5e-324, -0.0) for t in tops]
    for k, column in enumerate(zip(*values, strict=True)):
        trip, _, cleared = _cycle(pair, make_state, k, {"tau": column})
        assert trip is None and cleared, column
    assert pair.screened.clamps == [4] * N  # up(t), down(-t), +-1e300: the limit itself is not a clamp
    for k, bad in enumerate((math.nan, math.inf, -math.inf), start=20):
        fresh = both(cfg)
        trip, _, cleared = _cycle(fresh, make_state, k, {"tau": (0.1, bad, 0.0)})
        assert trip.check == "torque_command" and not cleared


INPUTS = ([(f"{v}{i}", i) for v in ("q", "dq", "qd", "tau") for i in range(N)]
          + [(f"w{a}", a) for a in range(6)] + [(f"heartbeat_{name}", name) for name in NODES])


def _bad(field: str, where, v: float) -> dict:
    if field.startswith("heartbeat"):
        return {"nodes": {where: {"heartbeat_age": v}}}
    if field.startswith("w"):
        return {"wrench": np.array(one(0.0, where, v, 6))}
    if field.startswith("qd"):
        return {"qd": tuple(one(0.1, where, v, N))}
    if field.startswith("q"):
        return {"q": np.array(one(0.1, where, v, N))}
    return {field.rstrip("0123456789"): tuple(one(0.0, where, v, N))}


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf], ids=["nan", "inf", "-inf"])
@pytest.mark.parametrize("field, where", INPUTS, ids=[f for f, _ in INPUTS])
def test_a_value_that_is_not_finite_is_never_cleared(cfg, make_state, both, field, where, value):
    """Run for state_not_finite_cycles + 1 cycles: NaN in qd or a heartbeat age passes the Python checks
    (NaN compares False), the rest trips; the screen clears none of those cycles."""
    pair = both(cfg)
    assert _cycle(pair, make_state, 0, {}) == (None, True, True)  # started
    spec = _bad(field, where, value)
    for k in range(1, cfg.safety.state_not_finite_cycles + 2):
        trip, state_cleared, command_cleared = _cycle(pair, make_state, k, spec)
        checked = command_cleared if field.startswith(("qd", "tau")) else state_cleared
        assert not checked, k
        if trip is not None:
            break


def test_a_run_of_non_finite_cycles_is_counted_by_python_and_reset_by_the_screen(cfg, make_state, both):
    pair = both(cfg)
    n = cfg.safety.state_not_finite_cycles
    assert _cycle(pair, make_state, 0, {})[0] is None
    for k in range(1, n):  # n - 1 not finite: counted, no trip
        assert pair.state(make_state(k, q=np.array([0.1, math.nan, 0.1])))[0] is None
    assert pair.python.counters.not_finite == n - 1
    assert _cycle(pair, make_state, n, {}) == (None, True, True)  # the count is reset here, by the screen
    for k in range(n + 1, 2 * n + 1):
        trip, _ = pair.state(make_state(k, wrench=np.array(one(0.0, 3, math.nan, 6))))  # inf: force_limit
    assert trip.check == "state_not_finite" and trip.cycle == 2 * n


def test_a_frame_missing_n_minus_1_then_n_cycles(cfg, make_state, both):
    pair = both(cfg)
    n = cfg.safety.missing_cycles
    cleared = []
    k = 0
    for run in (n - 1, n):
        assert _cycle(pair, make_state, k, {})[0] is None
        cleared.append(pair.cleared()[0])
        k += 1
        for _ in range(run):
            trip, state_cleared = pair.state(make_state(k, missing=("joint2/ENC_STATE",),
                                                        stale=("joint2/ENC_STATE",)))
            assert not state_cleared
            k += 1
        if run == n - 1:
            assert trip is None
            trip, state_cleared = pair.state(make_state(k))  # complete: Python resets the run of misses
            assert trip is None and not state_cleared and pair.screened.counters.missing == {}
            k += 1
    assert trip.check == "frames_missing" and trip.value == n and "stale copies came instead" in trip.reason


def test_start_up_with_stale_frames_then_a_complete_cycle(cfg, make_state, both):
    pair = both(cfg)
    for k in range(3):  # late (stale) copies during start-up are not counted; a frame that is absent is
        missing = ("joint1/ENC_STATE", "daq/DAQ_B")
        stale = missing if k != 2 else ("joint1/ENC_STATE",)
        trip, state_cleared = pair.state(make_state(k, q=np.full(N, math.nan), missing=missing, stale=stale))
        assert trip is None and not state_cleared
    assert pair.python.counters.started is False and pair.python.counters.missing == {"daq/DAQ_B": 1}
    assert pair.state(make_state(3)) == (None, False)  # complete, but a run of misses to reset: Python
    assert pair.python.counters.started is True
    assert pair.state(make_state(4)) == (None, True)


def test_the_first_complete_cycle_starts_the_count_in_the_screen(cfg, make_state, both):
    pair = both(cfg)
    assert pair.state(make_state(0), ZERO) == (None, True)  # the screen sets _started, as Python would
    assert pair.screened.counters.started is True


def test_no_complete_cycle_within_the_start_up_bound_trips(cfg, make_state, both):
    pair = both(cfg)
    bound = pair.python._startup_cycles
    missing = ("joint3/ENC_STATE",)
    for k in range(bound):
        trip, state_cleared = pair.state(make_state(k, missing=missing, stale=missing))
        assert not state_cleared
    assert trip.check == "frames_missing" and f"within {bound} cycles" in trip.reason


def test_a_frozen_channel_at_n_minus_1_and_n_identical_codes(cfg, make_state, both):
    n = cfg.safety.frozen_cycles
    pair = both(cfg)
    codes = np.array([5, 100, 200, 300, 400, 500], dtype=np.int64)
    for k in range(n - 1):  # n - 1 identical readings: the longest run is n - 2 repeats, clear
        assert pair.state(make_state(k, daq_counts=codes), ZERO) == (None, True), k
    assert pair.screened.counters.same == [n - 2] * 6
    trip, state_cleared = pair.state(make_state(n - 1, daq_counts=codes), ZERO)
    assert trip.check == "sensor_frozen" and trip.value == n and not state_cleared


def test_frozen_counts_through_invalid_and_moving_cycles(cfg, make_state, both):
    """Cycles with wrench_valid False do not read the codes; a moving channel resets its count."""
    pair = both(cfg)
    n = cfg.safety.frozen_cycles
    codes = np.array([1, 2, 3, 4, 5, 6], dtype=np.int64)
    trip = None
    for k in range(3 * n):
        moved = codes + (k % 2) * np.array([1, 0, 0, 0, 0, 0])  # F1 moves, F2..F6 hold
        trip, _ = pair.state(make_state(k, daq_counts=moved, wrench_valid=k % 3 != 0), ZERO)
        if trip is not None:
            break
    assert trip is not None and trip.check == "sensor_frozen" and "F2" in trip.reason


def _with_safety(cfg, **update):
    return cfg.model_copy(update={"safety": cfg.safety.model_copy(update=update)})


def test_late_cycles_consecutive_and_in_a_window_with_its_pruning(cfg, make_state, both):
    """A window of 3 in 6: entries age out at exactly cycle - 6 (`<=`), compared every cycle."""
    small = _with_safety(cfg, overrun_window=(3, 6), overrun_cycles=3)
    pair = both(small)
    late = [1, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 1, 0, 0, 0, 0, 0, 1, 1, 0, 0, 0, 0, 0, 0, 0, 1, 0, 1]
    overruns = 0
    for k, is_late in enumerate(late):
        overruns += is_late
        trip, state_cleared = pair.state(make_state(k, overruns=overruns), ZERO)
        assert trip is None, (k, trip)
        assert state_cleared is (not is_late), k  # every on-time cycle, with whatever the window holds
    trip, _ = pair.state(make_state(len(late), overruns=overruns + 1), ZERO)  # 30, 32, 33: 3 in 6
    assert trip.check == "loop_overrun" and "3 of the last 6" in trip.reason
    pair = both(small)
    for k in range(3):
        trip, _ = pair.state(make_state(k, overruns=k + 1), ZERO)
    assert trip.check == "loop_overrun" and "3 consecutive" in trip.reason


def test_a_window_already_full_is_left_to_python(cfg, make_state, both):
    """M entries in the window and an on-time cycle: Python trips (a state only reachable by hand, as the
    late cycle that adds the M-th entry trips first)."""
    from collections import deque

    m, n = cfg.safety.overrun_window
    pair = both(cfg)
    for sup in (pair.screened, pair.python):
        sup.counters.late_cycles = deque(range(100, 100 + m))  # the screen reads the counters where they are
    trip, state_cleared = pair.state(make_state(100 + m), ZERO)
    assert trip.check == "loop_overrun" and not state_cleared
    pair = both(cfg)
    for sup in (pair.screened, pair.python):
        sup.counters.late_cycles = deque(range(100, 100 + m))
    assert pair.state(make_state(100 + n), ZERO) == (None, True)  # the first entry ages out: M - 1 left
    assert list(pair.screened.counters.late_cycles) == list(range(101, 100 + m))


@pytest.mark.parametrize("channel", range(6))
@pytest.mark.parametrize("form", [np.array, list])
def test_a_saturated_channel_is_never_cleared(cfg, make_state, both, channel, form):
    pair = both(cfg)
    trip, state_cleared = pair.state(make_state(0, saturated=form(one(False, channel, True, 6))), ZERO)
    assert trip.check == "sensor_saturated" and trip.value == channel + 1 and not state_cleared


def test_finite_values_whose_sum_overflows_are_finite_and_left_to_python(cfg, make_state, both):
    """1e308 + 1e308 is inf, but each is finite: with limits that let such values through, no cycle is
    counted as not finite (a sum would have counted them, and the n-th such cycle found no value to name),
    and the screen leaves them to Python (its bound: |v| <= 1e300)."""
    huge = cfg.model_copy(update={"joints": [j.model_copy(update={"velocity_limit": 1.7e308})
                                             for j in cfg.joints]})
    pair = both(huge)
    assert pair.state(make_state(0), ZERO) == (None, True)
    for k in range(1, 2 + huge.safety.state_not_finite_cycles):
        trip, state_cleared = pair.state(make_state(k), (1e308, 1e308, 0.0))
        assert trip is None and not state_cleared and pair.python.counters.not_finite == 0
    assert pair.state(make_state(k + 1), (1e300, -1e300, 0.0)) == (None, True)  # within the bound: cleared


def test_an_overrun_count_that_goes_down_is_taken_as_it_is(cfg, make_state, both):
    pair = both(cfg)
    for k, overruns in enumerate((0, 0, 5, 5, 3, 3, 4)):
        pair.state(make_state(k, overruns=overruns), ZERO)
    assert pair.screened.counters.overruns_seen == 4


def test_records_flags_and_the_operator_go_to_python(cfg, make_state, both):
    released = EstopRecord(node="daq", node_id=4, asserted=False, source=1, t=0.2)
    pressed = EstopRecord(node="joint3", node_id=3, asserted=True, source=2, t=0.2)
    fault = FaultRecord(node="joint2", node_id=2, code=2, detail=0, state=3, t=0.0)
    for fields, check in [({"estops": (released,)}, None), ({"estops": (released, pressed)}, "estop_frame"),
                          ({"faults": (fault,)}, "node_fault"),
                          ({"nodes": {"joint1": {"fault": True}}}, "node_fault"),
                          ({"nodes": {"daq": {"watchdog": True}}}, "node_fault"),
                          ({"nodes": {"joint2": {"fault": 0}}}, None)]:  # falsy, not False: Python decides
        pair = both(cfg)
        trip, state_cleared = pair.state(make_state(0, **fields), ZERO)
        assert (trip.check if trip else None) == check and not state_cleared
    pair = both(cfg)
    assert pair.state(make_state(0), ZERO) == (None, True)
    pair.request_estop("SIGUSR1")
    trip, state_cleared = pair.state(make_state(1), ZERO)
    assert trip.check == "operator_estop" and not state_cleared
    assert pair.state(make_state(2), ZERO) == (trip, False)  # latched: the same trip, no check runs


_STRIDED = np.array([0.1, 99.0, 0.2, 99.0, 0.3, 99.0])[::2]  # a non-contiguous view: 99 is beyond every limit
_MASKED = np.ma.masked_array(np.full(N, 0.1), mask=[False, True, False])
FORMS = [
    # (field or check input, value, whether the screen reads it)
    ("q", [0.1, 0.2, 0.3], True), ("q", (0.1, 0.2, 0.3), True), ("q", _STRIDED, True),
    ("q", np.array([5.0, 0.1, 9.0, 0.1, 0.0, 0.1])[::2], True),  # beyond: trips (a stride misread clears)
    ("q", [0, 0, 0], False), ("q", np.full(N, 0.1, dtype=np.float32), False),
    ("q", np.full(N, 0.1, dtype=">f8"), False), ("q", np.full((1, N), 0.1), False), ("q", _MASKED, False),
    ("q", [0.1, 0.2], False), ("q", np.full(N + 1, 0.1), False),
    ("wrench", [0.0] * 6, True), ("wrench", np.zeros(6, dtype=np.float32), False),
    ("daq_counts", [1, 2, 3, 4, 5, 6], True), ("daq_counts", np.arange(6, dtype=np.int32), False),
    ("daq_counts", np.arange(6, dtype=float), False), ("daq_counts", np.arange(6, dtype=np.uint64), False),
    ("daq_counts", [1, 2, 3], False),
    ("saturated", [False] * 6, True), ("saturated", [0] * 6, False), ("saturated", np.zeros(6), False),
    ("saturated", np.zeros(6, dtype=np.int8), False), ("saturated", (), True),
    ("saturated", [False, 1.0, False, False, False, False], False),
    ("wrench_valid", np.bool_(True), False), ("wrench_valid", 1, False), ("wrench_valid", False, True),
    ("overruns", np.int64(0), False), ("overruns", False, False), ("missing", [], False),
    ("estops", [], False), ("nodes", "as a list", False), ("nodes", "an int age", False),
    ("nodes", "a numpy age", False), ("nodes", "a plain tuple", False),
    ("dq", np.full(N, 0.2), True), ("dq", [0.2] * N, True), ("dq", (0, 0, 0), False),
    ("dq", np.full(N, 0.2, dtype=np.float32), False), ("dq", None, True), ("dq", (0.2,) * (N + 1), False),
    ("qd", np.full(N, 0.1), True), ("qd", [0.1, 0.1, 0.1], True), ("qd", (0, 0, 0), False),
    ("tau", np.array([0.1, 5.0, -5.0]), True), ("tau", [np.float64(0.1)] * N, False), ("tau", None, True),
    ("tau", (0.1,) * (N + 1), False), ("tau", (0.1, 0.2), False),
]


def _form(make_state, k: int, name: str, value):
    """(state, dq, qd, tau) of a healthy cycle k with `name` given as `value`."""
    dq, qd, tau = ZERO, None, (0.1, -0.2, 0.05)
    if name == "nodes":
        nodes = make_state(k).nodes
        value = {"as a list": list(nodes),
                 "an int age": tuple(nd._replace(heartbeat_age=0) for nd in nodes),
                 "a numpy age": tuple(nd._replace(heartbeat_age=np.float64(0.01)) for nd in nodes),
                 "a plain tuple": tuple(tuple(nd) for nd in nodes)}[value]
    if name == "dq":
        return make_state(k), value, qd, tau
    if name == "qd":
        return make_state(k), dq, value, tau
    if name == "tau":
        return make_state(k), dq, qd, value
    if name == "daq_counts" and not isinstance(value, np.ndarray):
        value = [c + k for c in value]  # live codes: not frozen
    return make_state(k, **{name: value}), dq, qd, tau


@pytest.mark.parametrize("name, value, read", FORMS, ids=[f"{n}-{i}" for i, (n, _, _) in enumerate(FORMS)])
def test_inputs_of_every_form_give_the_same_results_and_the_forms_read_are_cleared(cfg, make_state, both,
                                                                                      name, value, read):
    pair = both(cfg)
    for k in range(3):
        result = pair.cycle(*_form(make_state, k, name, value))
        if result[0] is not None:
            break
    if read:
        trip, state_cleared, command_cleared = result
        screened = command_cleared if name in ("qd", "tau") else state_cleared
        assert screened or trip is not None, "the screen reads this form: it must clear it or Python trips"
        if trip is not None:
            assert not screened


def test_a_tripped_supervisor_stays_tripped_with_zero_torque(cfg, make_state, both):
    pair = both(cfg)
    trip, _, _ = _cycle(pair, make_state, 0, {"q": np.array([9.0, 0.0, 0.0])})
    assert trip.check == "joint_position"
    for k in range(1, 4):
        assert _cycle(pair, make_state, k, {}) == (trip, False, None)
        assert pair.screened.tau == ZERO


def _small(cfg):
    """Limits a short random sequence can reach: every count a few cycles."""
    return _with_safety(cfg, missing_cycles=3, state_not_finite_cycles=3, overrun_cycles=3,
                        overrun_window=(3, 6), frozen_cycles=4)


PICKS = 40  # bytes drawn a cycle, one per choice below (at most this many)


def _picker(data: bytes):
    """pick(healthy, *others): `healthy` for a byte below 248 (31 in 32), else one of all the values by the
    byte. With ~27 choices a cycle, about 40 % of the cycles are all clear (the screen's) and the rest
    carry a boundary or a bad value (Python's). One draw of bytes a cycle keeps generation fast."""
    byte = iter(data)

    def pick(*values):
        r = next(byte)
        return values[0] if r < 248 else values[r % len(values)]

    return pick


def _vector(pick, length, inside, limits):
    return [pick(inside, lo, hi, down(lo), up(hi), -0.0, math.nan, math.inf) for lo, hi in limits[:length]]


@st.composite
def sequences(draw):
    cycles = []
    overruns = 0
    codes = [10, 20, 30, 40, 50, 60]
    q_limits = list(zip(LIM.q_low.tolist(), LIM.q_high.tolist(), strict=True))
    w_limits = [(-t, t) for t in (LIM.fx_max, *LIM.wrench_max.tolist()[1:5], LIM.mz_max)]
    dq_limits = [(-t, t) for t in LIM.dq_max.tolist()]
    tau_limits = [(-t, t) for t in LIM.tau_max.tolist()]
    track = LIM.tracking_max
    for _ in range(draw(st.integers(1, 25))):
        pick = _picker(draw(st.binary(min_size=PICKS, max_size=PICKS)))
        q = _vector(pick, N, 0.1, q_limits)
        w = _vector(pick, 6, 0.0, w_limits)
        dq = pick(tuple(_vector(pick, N, 0.0, dq_limits)), None)
        qd = pick(tuple(v - pick(0.0, track, -track, up(track), math.nan) for v in q), None)
        tau = pick(tuple(_vector(pick, N, 0.1, tau_limits)), None)
        overruns += pick(0, 1)
        if pick(True, False):  # a live channel moves; otherwise the codes hold
            codes = [c + 1 + i % 2 for i, c in enumerate(codes)]
        missing = pick((), ("joint2/ENC_STATE",), ("daq/DAQ_A",))
        saturated = np.array(one(False, next(iter(codes)) % 6, pick(False, True), 6))
        age = pick(0.01, LIM.heartbeat_timeout, up(LIM.heartbeat_timeout), math.nan, math.inf)
        fields = {"q": np.array(q), "wrench": np.array(w), "overruns": overruns, "missing": missing,
                  "stale": pick((), missing), "daq_counts": np.array(codes, dtype=np.int64),
                  "saturated": saturated, "wrench_valid": pick(True, False),
                  "nodes": {NODES[codes[0] % len(NODES)]: {"heartbeat_age": age}}}
        cycles.append((fields, dq, qd, tau))
    return cycles


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(sequences())
def test_random_sequences_near_every_limit_agree_cycle_by_cycle(cfg, make_state, both, cycles):
    pair = both(_small(cfg))
    for k, (fields, dq, qd, tau) in enumerate(cycles):
        if pair.cycle(make_state(k, **fields), dq, qd, tau)[0] is not None:
            break


built = pytest.mark.skipif(not cores.built("safety"), reason="the compiled screen is not built")


@built
def test_the_screened_supervisor_is_collected(cfg):
    """The screen holds the supervisor's __dict__ and the dict the screen: a cycle the collector frees."""
    sup = Supervisor(cfg, core="compiled")
    gone = weakref.ref(sup)
    del sup
    gc.collect()
    assert gone() is None


@built
def test_which_one_runs(cfg):
    assert Supervisor(cfg, core="python").core == "python (asked for)"
    assert Supervisor(cfg, core="compiled").core == "compiled"
    with cores.forcing("python", "safety"):
        sup = Supervisor(cfg)
    assert sup._screen is None and sup.core == "python (asked for)"
    with pytest.raises(ValueError, match="core must be"):
        Supervisor(cfg, core="fast")


@built
def test_a_subclass_keeps_its_own_checks(cfg, make_state):
    """A subclass may add or change a check the screen does not know: it runs the Python checks alone."""

    class Stricter(Supervisor):
        def _wrench(self, state, w):
            return self._trip(state, "force_limit", "any wrench at all", None, None)

    sup = Stricter(cfg)
    assert sup._screen is None and "subclass" in sup.core
    assert sup.check(make_state()).reason == "any wrench at all"
    with pytest.raises(RigError, match="subclass"):
        Stricter(cfg, core="compiled")
