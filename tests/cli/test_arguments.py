"""Every command-line argument is checked when it is parsed: one line on stderr naming the argument, exit 2,
nothing loaded or started (issue 12, item 9)."""

import pytest

from rig.cli import main


@pytest.mark.parametrize(("argv", "fragment"), [
    (["run", "--seed", "-1"], "argument --seed: -1 is not a seed"),
    (["run", "--seed", "1e3"], "argument --seed: '1e3' is not an integer"),
    (["run", "--out", ""], "argument --out: an empty path"),
    (["run", "--duration", "nan"], "argument --duration: 'nan' is not a finite number"),
    (["run", "--duration", "inf"], "argument --duration: 'inf' is not a finite number"),
    (["run", "--fault", "sensor_stuck:channel=1,channel=2"], "argument --fault: 'sensor_stuck:channel=1,"
                                                             "channel=2': channel given twice"),
    (["run", "--fault", "meteor:node=joint1"], "unknown kind 'meteor'"),
    (["run", "--fault", "silent:joint1"], "'joint1' is not KEY=VALUE"),
    (["compare", "--seed", "-5"], "argument --seed: -5 is not a seed"),
    (["sim-serve", "--attach", "socketcand", "--port", "-1"], "argument --port: -1 is not a TCP port"),
    (["sim-serve", "--attach", "socketcand", "--port", "70000"], "argument --port: 70000 is not a TCP port"),
    (["sim-serve", "--attach", "slcan", "--seed", "x"], "argument --seed: 'x' is not an integer"),
    (["bus-load", "--rate", "0"], "argument --rate: '0' must be a number > 0"),
    (["bus-load", "--joints", "0"], "argument --joints: 0 must be at least 1"),
    (["calibrate", "--plan", "p.yaml", "--samples", "-3"], "argument --samples: -3 must be at least 1"),
    (["calibrate", "--plan", "p.yaml", "--settle-timeout", "-inf"], "argument --settle-timeout"),
    (["calibrate", "--plan", ""], "argument --plan: an empty path"),
])
def test_a_bad_argument_is_one_line_and_exit_2(argv, fragment, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # anything written by mistake would land here
    assert main(argv) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0], err
    assert lines[0].startswith(f"rig {argv[0]}: error: ")
    assert not list(tmp_path.iterdir())  # refused before anything was created


@pytest.mark.parametrize(("fault", "fragment"), [
    ("sensor_stuck:channel=1,value=99999999", "faults.0 (sensor_stuck).value: ADC code 99999999 is outside"),
    ("silent:node=true", "faults.0.silent.node"),  # not node 1: a bool is not a node id
    ("encoder_jump:node=joint1,counts=1e9", "faults.0.encoder_jump.counts"),
])
def test_a_fault_value_is_checked_with_the_config_by_key_path(fault, fragment, capsys, tmp_path):
    assert main(["run", "--out", str(tmp_path), "--fault", fault]) == 2
    err = capsys.readouterr().err
    assert fragment in err and "Traceback" not in err, err
    assert not list(tmp_path.iterdir())


def test_help_still_exits_0(capsys):
    assert main(["run", "--help"]) == 0
    assert "--fault" in capsys.readouterr().out
