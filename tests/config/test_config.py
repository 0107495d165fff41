"""The config is the contract every piece reads: it must load, and refuse bad input with the key path."""


import pytest
from pydantic import ValidationError

from rig.config import ConfigError
from rig.loading import load_config


def test_default_config_carries_table_2_and_3():
    cfg = load_config()
    assert [link.mass for link in cfg.arm.links] == [0.850, 0.850, 1.700]
    assert [link.inertia for link in cfg.arm.links] == [0.0075, 0.0075, 0.0900]
    assert cfg.control.p == 2.5 and cfg.control.k0 == 0.35 and cfg.control.rho == (0.75, 0.75, 0.75)
    assert cfg.arm.gravity == (0.0, 0.0)


def test_bad_value_names_key_path_value_and_expectation(config_error):
    msg = config_error(lambda d: d["joints"][1]["encoder"].__setitem__("counts_per_rev", -5))
    assert "joints.1.encoder.counts_per_rev" in msg and "-5" in msg and "greater than 0" in msg


def test_unknown_key_is_an_error(config_error):
    msg = config_error(lambda d: d["plant"].__setitem__("mass_factor", 1.0))
    assert "plant.mass_factor: unknown key" in msg


def test_every_problem_is_reported_at_once(config_error):
    def mutate(d):
        d["control"]["controller"] = "pid"
        d["sensor"]["d1"] = 0
    msg = config_error(mutate)
    assert "control.controller" in msg and "sensor.d1" in msg and "2 problems" in msg


def test_per_joint_lists_must_match_the_arm(config_error):
    msg = config_error(lambda d: d["plant"].__setitem__("viscous_friction", [0.1, 0.1]))
    assert "plant.viscous_friction has 2 entries" in msg


def test_node_ids_must_be_distinct(config_error):
    msg = config_error(lambda d: d["sensor"].__setitem__("node_id", 2))
    assert "node ids must be distinct" in msg


def test_missing_file_and_bad_yaml(tmp_path):
    with pytest.raises(ConfigError, match="cannot read config"):
        load_config(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("arm: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(bad)


def test_config_is_immutable():
    cfg = load_config()
    with pytest.raises(ValidationError, match="frozen"):
        cfg.control.p = 3.0


def test_the_five_names_are_one_list():
    from typing import get_args

    from rig.config.control import ControllerName
    from rig.control import VARIANTS
    from rig.experiment.table4 import CONTROLLERS, LABELS, PAPER

    names = get_args(ControllerName)
    assert names == CONTROLLERS == tuple(VARIANTS) == tuple(PAPER) == tuple(LABELS)
