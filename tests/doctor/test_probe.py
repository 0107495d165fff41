"""The timing probe's arithmetic on a fake clock: lateness percentiles, overruns, the verdict."""

import pytest

from rig.config.bus import TimingConfig
from rig.doctor.checks import Verdict
from rig.doctor.probe import measure, percentile, verdict

# spin_s 0: the clock sleeps right up to each period start, so a cycle's lateness is exactly how late the
# fake sleep returned (no spinning on a clock that only moves when slept on)
TIMING = TimingConfig(rate_hz=1000.0, spin_s=0.0)


class FakeClock:
    """A monotonic clock that moves only when slept on; sleep number i returns extra[i] s late."""

    def __init__(self, extra: dict[int, float]) -> None:
        self.t = 100.0
        self.extra = extra
        self.sleeps = 0

    def now(self) -> float:
        return self.t

    def sleep(self, seconds: float) -> None:
        self.t += seconds + self.extra.get(self.sleeps, 0.0)
        self.sleeps += 1


def probe(extra: dict[int, float]) -> tuple:
    clock = FakeClock(extra)
    result = measure(TIMING, 1.0, "fake", now=clock.now, sleep=clock.sleep)
    return result, clock


def test_percentiles_and_max_of_the_lateness():
    # 1000 cycles: 10 wake up 50 µs late, one 500 µs, the rest on time
    extra = {k: 50e-6 for k in range(100, 110)} | {500: 500e-6}
    result, clock = probe(extra)
    assert result.cycles == 1000
    assert result.p50_us == pytest.approx(0.0, abs=1e-3)
    assert result.p99_us == pytest.approx(50.0, abs=1e-3)  # the 990th smallest of 1000
    assert result.max_us == pytest.approx(500.0, abs=1e-3)
    assert result.overruns == 0
    # on the grid: cycle 999 begins 0.999 s after cycle 0, the late wake-ups did not push the grid back
    assert clock.t - 100.0 == pytest.approx(0.999, abs=1e-9)
    assert verdict(result, TIMING).verdict == Verdict.OK


def test_p99_above_a_tenth_of_the_period_warns():
    result, _ = probe({k: 150e-6 for k in range(0, 1000, 50)})  # 20 of 1000: the p99 is one of them
    assert result.p99_us == pytest.approx(150.0, abs=1e-3)
    check = verdict(result, TIMING)
    assert check.verdict == Verdict.WARN and "p99 150 µs" in check.found and "--realtime" in check.fix


def test_overruns_above_a_thousandth_of_the_cycles_fail():
    # a sleep 2 ms late puts the next cycle past its 0.8 ms window: an overrun each
    result, _ = probe({100: 2e-3, 400: 2e-3, 700: 2e-3})
    assert result.overruns == 3
    check = verdict(result, TIMING)
    assert check.verdict == Verdict.FAIL and "overruns 3" in check.found
    one, _ = probe({100: 2e-3})
    assert one.overruns == 1 and verdict(one, TIMING).verdict != Verdict.FAIL  # 0.1 % of 1000 is allowed


def test_nearest_rank_percentile():
    values = [float(v) for v in range(1, 101)]
    assert percentile(values, 0.5) == 50.0
    assert percentile(values, 0.99) == 99.0
    assert percentile(values, 1.0) == 100.0
    assert percentile([7.0], 0.99) == 7.0
