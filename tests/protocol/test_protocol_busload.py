"""Bus-load arithmetic: the default rig's cycle fits 1 kHz on 1 Mbit/s under 80 %, and it says when not."""

from __future__ import annotations

import pytest

from firmware_protocol import busload
from firmware_protocol.busload import budget, classic_bits, fd_bits, fd_length, schedule
from firmware_protocol.errors import BudgetError


@pytest.mark.parametrize("n", range(9))
def test_classic_worst_case_is_the_exact_stuffing_bound(n):
    # 47 fixed bits + 8n data + at most one stuff bit per 4 of the 34 + 8n stuffable bits after the first
    assert classic_bits(n) == 47 + 8 * n + (34 + 8 * n - 1) // 4 == 55 + 10 * n
    assert classic_bits(n, stuffing=False) == 47 + 8 * n


def test_classic_frames_carry_at_most_8_bytes():
    with pytest.raises(BudgetError, match="0..8"):
        classic_bits(9)


def test_schedule_comes_from_the_catalogue():
    s = {m.name: m for m in schedule(joints=3, daq_nodes=1)}
    cycle = {n: (m.length, m.count) for n, m in s.items() if m.schedule == "cycle"}
    assert cycle == {
        "SYNC": (1, 1), "TORQUE_CMD": (7, 1), "ENC_STATE": (4, 3), "DAQ_A": (7, 1), "DAQ_B": (7, 1)}
    assert (s["HEARTBEAT"].schedule, s["HEARTBEAT"].count) == ("periodic", 4)
    assert {n for n, m in s.items() if m.schedule == "event"} == {"NMT", "ESTOP", "FAULT"}
    two = {m.name: m.count for m in schedule(joints=2)}
    assert two["ENC_STATE"] == 2 and two["TORQUE_CMD"] == 1 and two["HEARTBEAT"] == 3


def test_default_cycle_fits_1khz_on_1mbit():
    b = budget(schedule(3, 1), rate_hz=1000, bitrate=1_000_000, ceiling=0.8, heartbeat_period_s=0.1)
    cycle = sum(f.worst_total for f in b.frames if f.schedule == "cycle")
    assert cycle == 65 + 125 + 3 * 95 + 125 + 125 == 725
    # 4 heartbeats of 85 bits (3 bytes: state, counter, boot) every 100 ms = 3.4 bits a 1 ms cycle
    assert b.worst_bits == pytest.approx(728.4)
    assert b.load == pytest.approx(0.7284) and b.fits
    assert b.nostuff_bits == pytest.approx(55 + 103 + 3 * 79 + 2 * 103 + 4 * 71 / 100)


def test_too_fast_does_not_fit_and_max_rate_is_the_edge():
    b = budget(schedule(3), rate_hz=2000, bitrate=1_000_000, ceiling=0.8)
    assert not b.fits and b.load == pytest.approx(726.7 / 500)  # 3 heartbeats of 85 bits / 200 cycles
    edge = budget(schedule(3), rate_hz=b.max_rate_hz, bitrate=1_000_000, ceiling=0.8)
    assert edge.load == pytest.approx(0.8, rel=1e-9)
    assert 1090 < b.max_rate_hz < 1110


def test_four_joints_need_a_catalogue_change():
    with pytest.raises(BudgetError, match="TORQUE_CMD carries 3 joints"):
        schedule(joints=4)


@pytest.mark.parametrize("kw", [
    dict(rate_hz=0, bitrate=1e6), dict(rate_hz=1000, bitrate=-1), dict(rate_hz=1000, bitrate=1e6, ceiling=0),
    dict(rate_hz=1000, bitrate=1e6, ceiling=1.2), dict(rate_hz=float("nan"), bitrate=1e6),
    dict(rate_hz=1000, bitrate=1e6, fd_data_bitrate=5e5),
    dict(rate_hz=1000, bitrate=1e6, heartbeat_period_s=0),
])
def test_bad_numbers_are_budget_errors(kw):
    with pytest.raises(BudgetError):
        budget(schedule(3), **kw)


def test_fd_lengths_round_up_to_valid_dlcs():
    assert [fd_length(n) for n in (0, 7, 8, 9, 13, 17, 33, 64)] == [0, 7, 8, 12, 16, 20, 48, 64]
    with pytest.raises(BudgetError):
        fd_length(65)


def test_fd_estimate():
    # at one rate FD costs more than classic (longer CRC, more control bits); the data phase wins it back
    assert fd_bits(7, 1e6, 1e6) > classic_bits(7)
    assert fd_bits(7, 1e6, 2e6) < classic_bits(7)
    # 7 bytes at 1/2 Mbit/s: 34 nominal bits + (5 + 56 + 15 stuff + 4 + 17 + 6) data bits at half the time
    assert fd_bits(7, 1e6, 2e6) == pytest.approx(34 + 103 / 2)
    assert fd_bits(64, 1e6, 5e6) == pytest.approx(34 + (5 + 512 + 129 + 4 + 21 + 7) / 5)
    fd = budget(schedule(3), rate_hz=1000, bitrate=1e6, fd_data_bitrate=2e6)
    classic = budget(schedule(3), rate_hz=1000, bitrate=1e6)
    assert fd.load < classic.load and fd.max_rate_hz > 1.3 * classic.max_rate_hz


def test_events_are_shown_not_counted():
    b = budget(schedule(3), rate_hz=1000, bitrate=1e6)
    assert {e.name for e in b.events} == {"NMT", "ESTOP", "FAULT"}
    assert all(f.schedule != "event" for f in b.frames)
    assert isinstance(b, busload.Budget)
