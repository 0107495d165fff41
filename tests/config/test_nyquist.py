"""One rule for every estimator (issue 23 item 10): each frequency of the chosen method lies below the
control rate's Nyquist frequency, refused by the schema with its key path before any estimator is built."""

import pytest

from rig.config import ConfigError, parse_config


@pytest.mark.parametrize("method, key", [
    ("tracking", "bandwidth_hz"), ("observer", "bandwidth_hz"), ("butterworth", "cutoff_hz"),
])
@pytest.mark.parametrize("value", [500.0, 5000.0])  # at Nyquist (1 kHz / 2) and the 5000
def test_a_frequency_at_or_above_nyquist_is_refused_for_every_method(raw, method, key, value):
    raw["estimation"] = {"method": method, method: {key: value}}
    with pytest.raises(ConfigError) as info:
        parse_config(raw, "c.yaml")  # the schema alone: the same rule whichever estimator code runs later
    assert f"estimation.{method}.{key}: {value:g} Hz is not below the control rate's Nyquist frequency " \
           "500 Hz (timing.rate_hz / 2)" in str(info.value), info.value


def test_just_below_nyquist_passes_and_the_rule_follows_the_rate(raw):
    raw["estimation"] = {"method": "tracking", "tracking": {"bandwidth_hz": 499.0}}
    assert parse_config(raw).estimation.tracking.bandwidth_hz == 499.0
    raw["timing"]["rate_hz"] = 500.0
    with pytest.raises(ConfigError, match=r"estimation.tracking.bandwidth_hz: 499 Hz .* 250 Hz"):
        parse_config(raw)


def test_only_the_chosen_method_is_held_to_the_rate(raw):
    """A method not chosen keeps settings that need not suit this rate: switching is by `method` alone."""
    raw["estimation"] = {"method": "observer", "butterworth": {"cutoff_hz": 5000.0}}
    assert parse_config(raw).estimation.butterworth.cutoff_hz == 5000.0
