"""Configs that compose (issue 25 item 2): `base: FILE` relative to the file, chains, a cycle refused, merged
key by key with lists replaced whole, and errors naming the file a wrong value came from."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from rig.campaign.spec import plan_from_text
from rig.config import DEFAULT_CONFIG, ConfigError
from rig.loading import config_from_dict, load_config

CLI = "import sys; from rig.cli import main; sys.exit(main(sys.argv[1:]))"
DEFAULT = load_config()


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def _refused(path: Path) -> str:
    with pytest.raises(ConfigError) as info:
        load_config(path)
    return str(info.value)


def test_a_hil_config_of_only_its_bus_section_is_refused_without_a_base_and_runs_with_one(tmp_path):
    """The issue's case: `bus:` alone was four "Field required" errors; on a base it is the whole config."""
    bus = "bus:\n  kind: serial\n  serial: {url: 'socket://127.0.0.1:1'}\n"
    assert "Field required" in _refused(_write(tmp_path / "bus.yaml", bus))
    cfg = load_config(_write(tmp_path / "hil.yaml", f"base: {DEFAULT_CONFIG}\n{bus}"))
    assert cfg.model_copy(update={"bus": DEFAULT.bus}) == DEFAULT and cfg.bus.kind == "serial"


def test_only_what_differs_merged_key_by_key_and_lists_replaced_whole(tmp_path):
    over = _write(tmp_path / "hil.yaml", f"base: {DEFAULT_CONFIG}\nbus:\n  kind: serial\n  serial: "
                  "{url: 'socket://127.0.0.1:1'}\nsafety:\n  torque_limits: [0.5, 0.5, 0.5]\n")
    cfg = load_config(over)
    assert cfg.bus.kind == "serial" and cfg.bus.serial.url == "socket://127.0.0.1:1"
    assert cfg.bus.serial.baudrate == DEFAULT.bus.serial.baudrate  # a key the overlay did not name
    assert cfg.bus.can == DEFAULT.bus.can
    assert cfg.safety.torque_limits == (0.5, 0.5, 0.5)
    assert cfg.safety.model_copy(update={"torque_limits": DEFAULT.safety.torque_limits}) == DEFAULT.safety
    assert cfg.model_copy(update={"bus": DEFAULT.bus, "safety": DEFAULT.safety}) == DEFAULT


def test_a_list_is_replaced_whole_not_item_by_item(tmp_path):
    """joints: [...] in an overlay states every joint: one joint given is one joint, and the config then
    refuses the count against arm.links, naming the overlay as where joints came from."""
    one = yaml.safe_dump({"joints": [DEFAULT.model_dump(mode="json")["joints"][0]]})
    msg = _refused(_write(tmp_path / "one.yaml", f"base: {DEFAULT_CONFIG}\n{one}"))
    assert msg.endswith(f"\n  {tmp_path / 'one.yaml'}: joints has 1 entries but arm.links has 3"), msg


def test_a_chain_of_bases_each_relative_to_its_own_file(tmp_path):
    _write(tmp_path / "lab" / "rig.yaml", f"base: {DEFAULT_CONFIG}\nseed: 7\nname: lab-rig\n")
    _write(tmp_path / "lab" / "runs" / "slow.yaml", "base: ../rig.yaml\ntiming: {rate_hz: 500.0}\n")
    top = _write(tmp_path / "mine" / "today.yaml", "base: ../lab/runs/slow.yaml\nseed: 9\n")
    cfg = load_config(top)
    assert (cfg.seed, cfg.name, cfg.timing.rate_hz) == (9, "lab-rig", 500.0)
    assert cfg.timing.deadline_fraction == DEFAULT.timing.deadline_fraction


@pytest.mark.parametrize("loop", [["a.yaml"], ["a.yaml", "b.yaml"], ["a.yaml", "b.yaml", "c.yaml"]])
def test_a_cycle_of_bases_is_refused(tmp_path, loop):
    for here, there in zip(loop, [*loop[1:], loop[0]], strict=True):
        _write(tmp_path / here, f"base: {there}\nseed: 1\n")
    msg = _refused(tmp_path / loop[0])
    assert msg.endswith("comes back to a file already in the chain") and "\n" not in msg, msg
    assert f" -> {tmp_path / loop[0]} comes back" in msg and msg.startswith(str(tmp_path / loop[-1])), msg


@pytest.mark.parametrize("base, expect", [
    ("missing.yaml", "cannot read config {dir}/missing.yaml: No such file or directory"),
    ("[1, 2]", "{dir}/c.yaml: base: expected the path of a config file, got [1, 2]"),
    ("''", "{dir}/c.yaml: base: expected the path of a config file, got ''"),
])
def test_a_bad_base_is_one_line(tmp_path, base, expect):
    msg = _refused(_write(tmp_path / "c.yaml", f"base: {base}\n"))
    assert msg == expect.format(dir=tmp_path), msg


def test_errors_name_the_file_each_wrong_value_came_from(tmp_path):
    base = _write(tmp_path / "base.yaml", DEFAULT_CONFIG.read_text().replace("seed: 0", "seed: -1", 1))
    top = _write(tmp_path / "top.yaml", "base: base.yaml\ntiming: {rate_hz: '1000'}\n")
    msg = _refused(top)
    lines = msg.splitlines()
    assert lines[0] == f"{top} (on {base}): invalid config (2 problems)", msg
    assert f"  {base}: seed: Input should be greater than or equal to 0 (got -1)" in lines, msg
    assert f"  {top}: timing.rate_hz: Input should be a valid number (got '1000')" in lines, msg


def test_a_cross_section_error_names_the_file_of_the_key_it_leads_with(tmp_path):
    top = _write(tmp_path / "top.yaml", f"base: {DEFAULT_CONFIG}\nsafety: {{torque_limits: [5, 1, 1]}}\n")
    msg = _refused(top)
    assert f"\n  {top}: safety.torque_limits.0: 5.0 N·m is above joint1's drive limit " in msg, msg


def test_every_file_of_a_chain_is_held_to_the_reader_s_rules(tmp_path):
    _write(tmp_path / "base.yaml", DEFAULT_CONFIG.read_text() + "seed: 3\n")
    msg = _refused(_write(tmp_path / "top.yaml", "base: base.yaml\n"))
    assert msg.startswith(f"{tmp_path / 'base.yaml'}: seed: key given twice (lines 4 and "), msg


def test_a_campaign_spec_s_base_may_itself_be_an_overlay(tmp_path):
    """One mechanism: a spec's base: names a config, which is read like any other (with its bases)."""
    _write(tmp_path / "slow.yaml", f"base: {DEFAULT_CONFIG}\ntiming: {{rate_hz: 500.0}}\n")
    spec = "base: slow.yaml\ncontrollers: [nom]\nvary: {seed: [1, 2]}\n"
    plan = plan_from_text(spec, "spec.yaml", tmp_path)
    assert plan.base["timing"]["rate_hz"] == 500.0 and len(plan.runs) == 2


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", CLI, *args], capture_output=True, text=True, timeout=300,
                          cwd=cwd)


def test_rig_config_show_prints_the_resolved_config_which_reads_back_the_same(tmp_path):
    top = _write(tmp_path / "top.yaml", f"base: {DEFAULT_CONFIG}\nseed: 5\nsafety: {{torque_limits: "
                 "[0.5, 0.5, 0.5]}\n")
    done = _cli("config", "show", "--config", str(top), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(f"# rig config show: {top}\n#   on {DEFAULT_CONFIG}\n"), done.stdout
    shown = yaml.safe_load(done.stdout)
    assert "base" not in shown and shown["estimation"]["tracking"]["order"] == 3  # every default written
    assert config_from_dict(shown) == load_config(top)
    resolved = _write(tmp_path / "resolved.yaml", done.stdout)
    assert load_config(resolved) == load_config(top)


def test_rig_config_show_refuses_a_bad_chain_in_one_line(tmp_path):
    _write(tmp_path / "a.yaml", "base: a.yaml\n")
    done = _cli("config", "show", "--config", "a.yaml", cwd=tmp_path)
    assert done.returncode == 2 and done.stdout == ""
    loop = "a.yaml: base: a.yaml -> a.yaml comes back to a file already in the chain"
    assert done.stderr == f"rig config: error: {loop}\n", done.stderr
