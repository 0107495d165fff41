"""Safety limits that are missing or could not be enforced are rejected on load, naming the key path."""

import pytest

from rig.config.root import force_limits
from rig.loading import config_from_dict
from rig.sensor.equations import axis_ranges


def test_default_limits_resolve_to_a_fraction_of_the_sensor_range(raw):
    cfg = config_from_dict(raw)
    ranges = axis_ranges(cfg.sensor.d1, cfg.sensor.d2, cfg.sensor.cell_range)
    assert force_limits(cfg) == pytest.approx(tuple(0.9 * ranges), rel=1e-12)
    assert force_limits(cfg)[0] == pytest.approx(0.9 * 44.1)  # Table 1's Fx range


def test_a_config_without_a_safety_block_is_rejected(config_error):
    msg = config_error(lambda d: d.pop("safety"))
    assert "safety" in msg and "Field required" in msg


def test_a_missing_limit_is_rejected_with_its_key(config_error):
    msg = config_error(lambda d: d["safety"].pop("tracking_error_limit_deg"))
    assert "safety.tracking_error_limit_deg" in msg


def test_torque_limit_above_the_drive_is_rejected(config_error):
    msg = config_error(lambda d: d["safety"].update(torque_limits=[1.0, 2.5, 1.0]))
    assert "safety.torque_limits.1" in msg and "joints.1.motor.torque_limit = 2.0" in msg


def test_torque_limits_need_one_per_joint(config_error):
    msg = config_error(lambda d: d["safety"].update(torque_limits=[1.0, 1.0]))
    assert "safety.torque_limits has 2 entries" in msg


def test_force_fraction_above_one_exceeds_the_sensor(config_error):
    msg = config_error(lambda d: d["safety"].update(force_fraction=1.2))
    assert "safety.force_fraction" in msg


def test_explicit_force_limit_above_the_sensor_range_is_rejected(config_error):
    # Fz's range is 14.7 * sqrt(3) = 25.46 N (eq. 25 with every F_i at full scale).
    msg = config_error(lambda d: d["safety"].update(force_limits=[40.0, 29.0, 26.0, 0.5, 0.6, 0.5]))
    assert "safety.force_limits.2 (Fz)" in msg and "25.46" in msg


def test_constraint_force_limit_above_the_force_limit_could_never_trip(config_error):
    msg = config_error(lambda d: d["safety"].update(constraint_force_limits=[20.0, 0.6]))
    assert "safety.constraint_force_limits.1 (Mz)" in msg


def test_constraint_force_limit_equal_to_the_force_limit_could_never_trip_either(config_error, raw):
    # force_limit runs first and trips on |Fx| > its limit: a constraint limit equal to it is never reached.
    cfg = config_from_dict(raw)
    fx = force_limits(cfg)[0]
    msg = config_error(lambda d: d["safety"].update(constraint_force_limits=[fx, 0.4]))
    assert "safety.constraint_force_limits.0 (Fx)" in msg and "could never trip" in msg


def test_heartbeat_timeout_must_exceed_the_heartbeat_period(config_error):
    msg = config_error(lambda d: d["safety"].update(heartbeat_timeout_s=0.1))
    assert "safety.heartbeat_timeout_s" in msg and "timing.heartbeat_period_s" in msg


def test_counts_must_be_at_least_one(config_error):
    msg = config_error(lambda d: d["safety"].update(missing_cycles=0))
    assert "safety.missing_cycles" in msg


def test_the_host_must_notice_silence_before_the_drives_watchdog_does(config_error):
    # 20 cycles at 1 kHz = 20 ms = the default drives' watchdog: the host would learn of it from FAULTs.
    msg = config_error(lambda d: d["safety"].update(missing_cycles=20))
    assert "safety.missing_cycles" in msg and "joints.0.motor.watchdog_s (20 ms)" in msg


@pytest.mark.parametrize(("window", "expected"), [
    ([0, 100], "safety.overrun_window.0: must be >= 1"),
    ([10, 5], "safety.overrun_window: M = 10 late cycles cannot fit in the last N = 5"),
    ([10], "safety.overrun_window"),
])
def test_the_overrun_window_is_validated(config_error, window, expected):
    msg = config_error(lambda d: d["safety"].update(overrun_window=window))
    assert expected in msg


def test_the_overrun_window_is_required(config_error):
    msg = config_error(lambda d: d["safety"].pop("overrun_window"))
    assert "safety.overrun_window" in msg
