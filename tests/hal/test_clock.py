"""The two clocks behind the same HAL code: lockstep (t = k·period, no sleeping) and the wall clock
(a grid of period starts, overruns counted and the grid moved instead of a burst of catch-up cycles)."""

import time

import pytest

from rig.clock import LockstepClock, WallClock
from rig.config import load_config
from rig.hal import Rig
from rig.transport import CanTransport


def timing(**update):
    return load_config().timing.model_copy(update=update)


def test_lockstep_time_is_the_cycle_index_times_the_period():
    c = LockstepClock(timing(rate_hz=500.0, lockstep_timeout_s=0.25))
    c.start()
    assert [c.begin(k) for k in (0, 1, 7)] == [0.0, 0.002, 7 * 0.002]
    before = time.monotonic()
    assert before + 0.25 <= c.deadline() <= time.monotonic() + 0.25
    assert c.overruns == 0


def test_wall_clock_keeps_to_its_grid_and_sets_the_deadline_inside_the_period():
    c = WallClock(timing(rate_hz=200.0, deadline_fraction=0.5))
    c.start()
    for k in range(5):
        t = c.begin(k)
        assert t == pytest.approx(k * 0.005, abs=1e-12)  # the grid, not when the call happened to return
        assert c.deadline() - (c._origin + t) == pytest.approx(0.0025)
    assert time.monotonic() - c._origin >= 4 * 0.005  # it did wait for the grid


def test_a_cycle_late_by_a_whole_period_is_counted_and_the_grid_moves():
    c = WallClock(timing(rate_hz=20.0))  # 50 ms periods: generous against scheduling noise
    c.start()
    c.begin(0)
    time.sleep(0.2)  # the "controller" ran four periods long
    t1 = c.begin(1)
    assert c.overruns == 1 and t1 >= 0.2
    t2 = c.begin(2)  # next period on the moved grid: one period after the late start, no second overrun
    assert c.overruns == 1 and t2 == pytest.approx(t1 + 0.05, abs=1e-9)


def test_the_same_hal_runs_paced_by_the_wall_clock(fake):
    from_cfg, node = fake()
    cfg = from_cfg.model_copy(update={"timing": from_cfg.timing.model_copy(update={"rate_hz": 50.0})})
    with Rig(cfg, CanTransport.open(cfg.bus.can), clock=WallClock(cfg.timing)) as r:
        r.configure()
        r.activate()
        node.counts = [11, 22, 33]
        states = [r.cycle() for _ in range(5)]
    assert [s.counter for s in states] == [0, 1, 2, 3, 4]
    assert [round(s.t, 9) for s in states] == [0.0, 0.02, 0.04, 0.06, 0.08]
    # 16 ms windows (0.8 of 20 ms) for a fake answering at once: a miss would be a 16 ms stall.
    assert all(s.complete for s in states) and states[-1].counts.tolist() == [11, 22, 33]
