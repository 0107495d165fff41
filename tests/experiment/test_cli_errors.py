"""Expected failures of rig run / rig compare: one line, a non-zero code, no traceback, nothing moved."""

from __future__ import annotations

import json

import pytest
import yaml

from rig.cli import main
from rig.config import DEFAULT_CONFIG
from rig.runlog import RunFolder


def test_duration_must_be_positive(tmp_path, capsys):
    assert main(["run", "--duration", "-1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "rig run: error: argument --duration: '-1' must be a number > 0" in err and "Traceback" not in err
    assert not list(tmp_path.iterdir())  # refused before a folder exists


def test_unwritable_out_is_one_line(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert main(["run", "--duration", "0.01", "--out", str(blocker / "runs")]) == 2
    err = capsys.readouterr().err
    assert f"cannot create a run folder under {blocker / 'runs'}" in err and "Traceback" not in err


def test_compare_refuses_the_real_rig(capsys):
    assert main(["compare", "--backend", "rig"]) == 2
    assert "compare runs the five back to back on the simulated rig only" in capsys.readouterr().err


def test_compare_stops_at_the_first_run_that_does_not_complete(tmp_path, capsys):
    data = yaml.safe_load(DEFAULT_CONFIG.read_text())
    data["bus"]["can"]["channel"] = "cli-compare-stop"
    data["faults"] = [{"kind": "drive_fault", "node": "joint1", "after": 0.005}]
    cfg = tmp_path / "faulty.yaml"
    cfg.write_text(yaml.safe_dump(data))
    out = tmp_path / "runs"
    assert main(["compare", "--config", str(cfg), "--out", str(out), "--duration", "0.05"]) == 1
    err = capsys.readouterr().err
    assert "nom did not complete; the remaining controllers were not run" in err
    (folder,) = list(out.iterdir())  # nn1..fs2 never started
    assert json.loads((folder / RunFolder.STOP).read_text())["check"] == "node_fault"


@pytest.mark.parametrize("fault", ["drop:node=joint2,frame=ENC_STATE", "drop:node=daq,frame=DAQ_B"])
def test_a_state_frame_missing_from_the_start_trips_the_frame_check(tmp_path, fault):
    """Before a node's first frame there is nothing to estimate or control; the frame check decides."""
    data = yaml.safe_load(DEFAULT_CONFIG.read_text())
    data["bus"]["can"]["channel"] = "cli-missing-start-" + fault.split(",")[1]
    data["timing"]["lockstep_timeout_s"] = 0.02  # each lost frame is waited for this long in lockstep
    cfg = tmp_path / "drop.yaml"
    cfg.write_text(yaml.safe_dump(data))
    code = main(["run", "--config", str(cfg), "--out", str(tmp_path / "runs"), "--duration", "0.05",
                 "--fault", fault])
    assert code == 1
    (folder,) = list((tmp_path / "runs").iterdir())
    stop = json.loads((folder / RunFolder.STOP).read_text())
    assert stop["check"] == "frames_missing", stop
    missing = data["safety"]["missing_cycles"]
    assert stop["cycle"] == missing - 1  # cycles 0..N-1 each miss it; the N-th miss trips
