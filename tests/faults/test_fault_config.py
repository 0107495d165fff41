"""Faults are configuration: YAML entries and `--fault KIND[:ARGS]` give the same validated objects."""

import copy

import pytest
import yaml

from rig.config import DEFAULT_CONFIG, ConfigError
from rig.config.faults import FAULT_KINDS, parse_fault_arg
from rig.config.root import resolve_node
from rig.loading import config_from_dict, load_config, with_faults


@pytest.fixture(scope="module")
def cfg():
    return load_config()


def test_the_cli_form_and_the_yaml_form_agree(cfg):
    raw = yaml.safe_load(DEFAULT_CONFIG.read_text())
    raw["faults"] = [{"kind": "silent", "node": "joint2", "after": 1.5},
                     {"kind": "drop", "rate": 0.01, "frame": "ENC_STATE"}]
    from_yaml = config_from_dict(copy.deepcopy(raw)).faults
    from_cli = with_faults(cfg, ["silent:node=joint2,after=1.5", "drop:rate=0.01,frame=ENC_STATE"]).faults
    assert from_yaml == from_cli
    assert from_cli[1].direction == "to_host" and from_cli[1].until is None


def test_every_kind_parses_with_its_defaults(cfg):
    needs = {"corrupt": "rate=0.001", "silent": "node=daq", "encoder_jump": "node=joint1,counts=5000",
             "sensor_stuck": "channel=2", "sensor_saturated": "channel=6", "drive_fault": "node=1",
             "estop": "node=joint3"}
    args = [f"{kind}:{needs[kind]}" if kind in needs else kind for kind in FAULT_KINDS]
    faults = with_faults(cfg, args).faults
    assert [f.kind for f in faults] == list(FAULT_KINDS)


def test_values_are_read_as_yaml_scalars():
    assert parse_fault_arg("sensor_saturated:channel=3,sign=-1,until=null") == {
        "kind": "sensor_saturated", "channel": 3, "sign": -1, "until": None}


@pytest.mark.parametrize("arg, expected", [
    ("melt", "does not match any of the expected tags"),
    ("drop:rat=0.1", "faults.0.drop.rat: unknown key"),
    ("drop:rate=1.5", "faults.0.drop.rate"),
    ("drop:rate", "'rate' is not KEY=VALUE"),
    ("silent:node=joint9", "faults.0 (silent).node: node 'joint9' is not configured"),
    ("drive_fault:node=daq", "'daq' is not a joint"),
    ("drive_fault:node=joint1,code=melted", "code 'melted' is not a fault code"),
    ("estop:node=daq,source=sneeze", "source 'sneeze' is not an e-stop source"),
    ("drop:frame=ENC", "faults.0 (drop).frame: 'ENC' is not a message"),
    ("delay:after=2.0,until=1.0", "until (1.0 s) must be after after (2.0 s)"),
    ("sensor_stuck:channel=7", "faults.0.sensor_stuck.channel"),
])
def test_bad_faults_are_rejected_before_anything_runs(cfg, arg, expected):
    with pytest.raises(ConfigError) as info:
        with_faults(cfg, [arg])
    assert expected in str(info.value)


def test_nodes_resolve_by_name_or_id(cfg):
    assert resolve_node(cfg, "joint2") == cfg.joints[1].node_id
    assert resolve_node(cfg, "daq") == cfg.sensor.node_id
    assert resolve_node(cfg, cfg.joints[0].node_id) == cfg.joints[0].node_id
    with pytest.raises(ValueError, match="not configured"):
        resolve_node(cfg, 17)
