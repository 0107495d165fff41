"""rig monitor's expected failures: one line on stderr and exit 2, before any screen is drawn."""

from __future__ import annotations

import pytest

from rig.cli import main


@pytest.mark.parametrize("argv, expected", [
    (["monitor", "{tmp}/nowhere"], "{tmp}/nowhere: no such run folder"),
    (["monitor", "--runs", "{tmp}"], "no run folder under {tmp}/"),
    (["monitor", "--bus", "{tmp}"], "--bus listens to the bus; it takes no RUN_DIR"),
    (["monitor", "--channel", "x", "{tmp}"], "--interface and --channel go with --bus"),
    (["monitor", "--window", "0", "{tmp}"], "--window must be a positive number of seconds, got 0.0"),
    (["monitor", "--bus", "--interface", "no-such-interface"],
     "cannot open CAN bus (interface 'no-such-interface', channel 'uarm') to listen"),
])
def test_bad_invocations_are_one_line(tmp_path, capsys, argv, expected):
    argv = [a.format(tmp=tmp_path) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("rig monitor: error: ") and expected.format(tmp=tmp_path) in err
    assert err.count("\n") == 1
