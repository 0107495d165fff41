"""The two clocks behind the same HAL code: lockstep (t = k·period, no sleeping) and the wall clock
(a grid of period starts, overruns counted and the grid moved instead of a burst of catch-up cycles)."""

import time

import pytest

from rig.clock import LockstepClock, PacedLockstepClock, WallClock
from rig.hal import Rig
from rig.loading import load_config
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


class FakeTime:
    """time.monotonic and time.sleep for a WallClock, moved only by the test (no timed tests).

    Each read advances READ_S, so the clock's spin to the period start ends after a bounded number of reads.
    """

    READ_S = 1e-6

    def __init__(self, t: float = 100.0) -> None:
        self.t = t
        self.slept: list[float] = []

    def now(self) -> float:
        self.t += self.READ_S
        return self.t

    def sleep(self, s: float) -> None:
        self.slept.append(s)
        self.t += s


# A few fake reads lie between begin() returning and deadline() being called (the SYNC is sent in
# between): the deadline is compared with the send time to that many READ_S.
READS = 5 * FakeTime.READ_S


def wall(fake: FakeTime, **update) -> WallClock:
    return WallClock(timing(**update), now=fake.now, sleep=fake.sleep)


def test_wall_clock_keeps_to_its_grid_and_gives_the_frames_their_window():
    fake = FakeTime()
    c = wall(fake, rate_hz=200.0, deadline_fraction=0.5)
    c.start()
    origin = fake.t
    for k in range(5):
        t = c.begin(k)
        assert t == pytest.approx(k * 0.005, abs=1e-12)  # the grid, not when the call happened to return
        assert fake.t >= origin + t  # it waited for the period start
        sent = fake.now()
        assert c.deadline() - sent == pytest.approx(0.0025, abs=READS)
    assert c.overruns == 0
    assert len(fake.slept) == 4  # slept through each period but the first, then spun


def test_a_cycle_late_by_a_whole_period_is_counted_and_the_grid_moves():
    fake = FakeTime()
    c = wall(fake, rate_hz=20.0)
    c.start()
    c.begin(0)
    fake.t += 0.2  # the "controller" ran four periods long
    t1 = c.begin(1)
    assert c.overruns == 1 and t1 >= 0.2
    t2 = c.begin(2)  # next period on the moved grid: one period after the late start, no second overrun
    assert c.overruns == 1 and t2 == pytest.approx(t1 + 0.05, abs=1e-9)


def test_a_cycle_that_begins_after_its_frame_window_is_an_overrun_and_keeps_a_full_window():
    fake = FakeTime()
    c = wall(fake, rate_hz=1000.0, deadline_fraction=0.8)
    c.start()
    origin = fake.t
    c.begin(0)
    fake.t = origin + 0.001 + 0.00085  # cycle 1 starts 0.85 ms late: its 0.8 ms window has passed
    t1 = c.begin(1)
    sent = fake.now()
    assert c.overruns == 1 and t1 == pytest.approx(0.00185, abs=READS)
    assert c.deadline() - sent == pytest.approx(0.0008, abs=READS)


def test_a_cycle_late_inside_its_window_is_no_overrun_and_waits_until_the_next_period():
    fake = FakeTime()
    c = wall(fake, rate_hz=1000.0, deadline_fraction=0.8)
    c.start()
    origin = fake.t
    c.begin(0)
    fake.t = origin + 0.001 + 0.0005  # 0.5 ms late: the frames get what is left of the period
    assert c.begin(1) == pytest.approx(0.001, abs=1e-12) and c.overruns == 0
    fake.now()  # the SYNC goes out
    assert c.deadline() == pytest.approx(origin + 0.002, abs=1e-12)


@pytest.mark.parametrize("loop_s", [0.00185, 0.0015, 0.0012, 0.00095])
def test_no_cycle_of_a_slow_loop_is_blind_without_being_counted(loop_s):
    """The review's case: a 1.85 ms loop at 1 kHz made every other cycle blind and none an overrun.

    Every cycle either counts an overrun or leaves its frames at least min(window, period - window)
    after the SYNC: a non-overrun cycle began at most `window` late and may run to the next period start.
    """
    fake = FakeTime()
    period, fraction = 0.001, 0.8
    c = wall(fake, rate_hz=1 / period, deadline_fraction=fraction)
    c.start()
    floor = min(fraction, 1 - fraction) * period - READS
    counted = 0
    for k in range(200):
        c.begin(k)
        sent = fake.now()
        overran = c.overruns > counted
        counted = c.overruns
        assert overran or c.deadline() - sent >= floor, f"cycle {k} blind and not counted"
        fake.t = sent + loop_s  # the rest of the cycle: the controller and the write
    if loop_s > period + fraction * period:  # late by more than the window every time
        assert c.overruns == 199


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


def test_paced_lockstep_waits_for_each_slot_and_is_never_late():
    """`rig run --pace`: cycle k starts no earlier than k·period after start, its time is still k·period,
    and a cycle behind its slot (the machine too slow) is neither late nor an overrun."""
    fake = FakeTime()
    c = PacedLockstepClock(timing(rate_hz=100.0), now=fake.now, sleep=fake.sleep)
    c.start()
    origin = fake.t
    assert c.begin(0) == 0.0 and fake.slept == []  # slot 0 is now
    assert c.begin(3) == 3 * 0.01
    assert fake.t >= origin + 0.03  # slept up to slot 3 ...
    assert fake.t - (origin + 0.03) < 10 * FakeTime.READ_S  # ... and not past it by more than a few reads
    fake.t += 1.0  # descheduled for a second: far behind slots 4..103
    slept = len(fake.slept)
    assert c.begin(4) == 4 * 0.01 and len(fake.slept) == slept  # no wait, no catch-up burst skipped
    assert c.late == 0.0 and c.overruns == 0
