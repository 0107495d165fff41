"""The shared reader's rules (issue 23 items 5, 7, 9): what YAML 1.1 would read silently or surprisingly is
one line naming the file, the key path and the line, in every kind of file the project reads."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from rig.calibration.plan import PlanError, load_plan
from rig.config import DEFAULT_CONFIG, ConfigError
from rig.devices.calibration import CalibrationError, load_calibration
from rig.loading import load_config
from rig.yamlfile import parse_yaml

CLI = "import sys; from rig.cli import main; sys.exit(main(sys.argv[1:]))"
ROOT = Path(__file__).resolve().parents[2]
UARM = DEFAULT_CONFIG.read_text()
UARM_LINES = UARM.count("\n")
IDENTITY = "matrix: [" + ", ".join(
    "[" + ", ".join("1" if i == j else "0" for j in range(6)) + "]" for i in range(6)) + "]\n"


def _config_error(tmp_path: Path, text: str) -> str:
    path = tmp_path / "c.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: ") and "\n" not in msg, msg
    return msg


def test_a_second_safety_block_appended_is_refused_naming_both_lines(tmp_path):
    """The issue's case: the relaxed limits appended after the real ones once ran, the last winning."""
    first = UARM.splitlines().index(next(s for s in UARM.splitlines() if s.startswith("safety:"))) + 1
    relaxed = "safety:\n  torque_limits: [2.0, 2.0, 2.0]\n  tracking_error_limit_deg: 170\n"
    msg = _config_error(tmp_path, UARM + relaxed)
    assert f"safety: key given twice (lines {first} and {UARM_LINES + 1})" in msg, msg


@pytest.mark.parametrize("text, path", [
    ("a:\n  b: 1\n  c: 2\n  b: 3\n", "a.b"),
    ("w: {watchdog_s: 0.1, watchdog_s: 9}\n", "w.watchdog_s"),
    ("j:\n  - {v: 1}\n  - {v: 2, v: 3}\n", "j.1.v"),
    ("a: 1\n'a': 2\n", "a"),  # quoted or not, the same text is the same key
])
def test_duplicate_keys_at_any_depth_and_in_flow_style(text, path):
    with pytest.raises(Exception, match=rf"^{path}: key given twice \(lines \d and \d\)"):
        parse_yaml(text)


@pytest.mark.parametrize("value, why", [
    ("16:40", "base-60"), ("1:30.5", "base-60"), ("0x5", "not a plain decimal integer"),
    ("010", "not a plain decimal integer"), ("0b11", "not a plain decimal integer"),
    ("1_000", "not a plain decimal integer"), ("1_000.5", "not a plain decimal number"),
    ("yes", "a boolean in YAML 1.1"), ("off", "a boolean in YAML 1.1"), ("On", "a boolean in YAML 1.1"),
    ("1" * 5000, "an integer of 5000 digits"),
])
def test_yaml_11_surprises_are_refused_by_key_path_and_line(value, why):
    with pytest.raises(Exception) as info:
        parse_yaml(f"a:\n  b: [1, {value}]\n")
    assert str(info.value).startswith("a.b.1: ") and why in str(info.value), info.value
    assert "(line 2)" in str(info.value)


def test_what_yaml_11_and_12_read_alike_still_reads():
    got = parse_yaml("a: [0, -3, +4, 1.5, .5, 2., 1e3, -2.5E-3, true, False, null, '16:40', '0x5', 'yes']\n")
    assert got == {"a": [0, -3, 4, 1.5, 0.5, 2.0, 1000.0, -0.0025, True, False, None, "16:40", "0x5", "yes"]}


@pytest.mark.parametrize("text, shown", [
    ("1: a\n", "key 1 (line 1) is read as int"), ("null: a\n", "key null (line 1) is read as null"),
    ("on: a\n", "key on (line 1) is read as bool"), ("? [x, y]\n: a\n", "key a collection (line 1)"),
])
def test_keys_are_text(text, shown):
    with pytest.raises(Exception, match=r"^\(top level\): " + shown.replace("(", r"\(").replace(")", r"\)")):
        parse_yaml(text)


def test_merge_keys_are_refused():
    with pytest.raises(Exception, match=r"^b: the merge key << \(line 3\) is not read"):
        parse_yaml("a: &a {x: 1}\nb:\n  <<: *a\n  y: 2\n")


def test_a_5000_digit_integer_in_a_config_names_the_key(tmp_path):
    msg = _config_error(tmp_path, UARM.replace("seed: 0", "seed: " + "9" * 5000, 1))
    assert "seed: an integer of 5000 digits" in msg and len(msg) < 300, msg


def test_a_load_plan_gets_the_same_rules(tmp_path):
    plan = (ROOT / "configs" / "loadplans" / "uarm-basic.yaml").read_text()
    path = tmp_path / "plan.yaml"
    path.write_text(plan.replace("samples: 200", "samples: " + "2" * 5000, 1))
    with pytest.raises(PlanError, match=r"capture\.samples: an integer of 5000 digits"):
        load_plan(path)
    path.write_text(plan + "name: again\n")
    with pytest.raises(PlanError, match=r"name: key given twice \(lines \d+ and \d+\)"):
        load_plan(path)


@pytest.mark.parametrize("extra, expect", [
    (IDENTITY, r"matrix: key given twice \(lines 1 and 3\)"),
    ("1: x\n", r"\(top level\): key 1 \(line 3\) is read as int, not text"),  # mixed types: once unsortable
])
def test_a_calibration_file_gets_the_same_rules(tmp_path, extra, expect):
    path = tmp_path / "cal.yaml"
    path.write_text(IDENTITY + "bias: [0, 0, 0, 0, 0, 0]\n" + extra)
    with pytest.raises(CalibrationError, match=rf"^{path}: {expect}"):
        load_calibration(path)


def test_a_fifo_as_the_calibration_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "cal.fifo"
    os.mkfifo(fifo)
    msg = _config_error(tmp_path, UARM.replace("calibration: null", f"calibration: {fifo}", 1))
    assert f"sensor.calibration: {fifo}: sensor calibration is a FIFO, not a regular file" in msg, msg


def test_rig_run_with_a_fifo_as_its_config_answers_at_once(tmp_path):
    """Before, the process blocked in open() until killed. The bound is no speed claim: a blocked open
    never returns, a refused one returns in the second or two the interpreter needs to start."""
    fifo = tmp_path / "config.fifo"
    os.mkfifo(fifo)
    done = subprocess.run([sys.executable, "-c", CLI, "run", "--config", str(fifo)],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert done.stderr.strip() == f"rig run: error: {fifo}: config is a FIFO, not a regular file"


def test_a_fault_option_s_values_are_read_by_the_same_rules():
    from rig.config.faults import parse_fault_arg

    assert parse_fault_arg("drop:rate=0.5,node=2") == {"kind": "drop", "rate": 0.5, "node": 2}
    with pytest.raises(ValueError, match=r"^--fault .drop:rate=0x5.: rate: 0x5 is not a plain decimal"):
        parse_fault_arg("drop:rate=0x5")
