"""Torque -> command slot: the catalogue's scale, the configured limit, the clamp count, refusals."""

import math

import pytest

from rig.devices.motor import MotorDriver
from rig.errors import RigError
from rig.loading import load_config

SCALE = 1e-4  # N·m per bit: the catalogue's TORQUE_CMD resolution (0.1 mN·m)


def driver(**motor):
    joint = load_config().joints[1]
    if motor:
        joint = joint.model_copy(update={"motor": joint.motor.model_copy(update=motor)})
    return MotorDriver(joint, newton_metre_per_bit=SCALE, raw_min=-32768, raw_max=32767)


def test_scaling_rounds_to_the_nearest_code():
    d = driver()
    assert d.command(1.23456) == 12346
    assert d.command(-0.01234) == -123
    assert d.command(0.0) == 0
    assert d.clamps == 0


def test_saturation_at_the_configured_limit_is_counted():
    d = driver()  # torque_limit 2.0 N·m in configs/uarm.yaml
    assert d.command(2.0) == 20000 and d.clamps == 0  # at the limit: not a clamp
    assert d.command(2.5) == 20000 and d.clamps == 1
    assert d.command(-7.0) == -20000 and d.clamps == 2


def test_a_limit_that_is_not_a_whole_code_never_rounds_past_it():
    d = driver(torque_limit=1.23456)
    assert d.command(5.0) == 12345  # 1.2345 N·m <= limit; 12346 would be 1.2346 > limit
    assert d.command(-5.0) == -12345


def test_the_slot_range_caps_a_larger_configured_limit():
    joint = load_config().joints[0]
    joint = joint.model_copy(update={"motor": joint.motor.model_copy(update={"torque_limit": 10.0})})
    d = MotorDriver(joint, newton_metre_per_bit=SCALE, raw_min=-32768, raw_max=32767)
    assert d.torque_limit == pytest.approx(3.2767)
    assert d.command(4.0) == 32767 and d.command(-4.0) == -32767 and d.clamps == 2


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_torque_is_refused_naming_the_joint(bad):
    d = driver()
    with pytest.raises(RigError, match=r"joint2 \(node 2\).*not finite"):
        d.command(bad)
    assert d.clamps == 0
