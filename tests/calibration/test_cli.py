"""`rig calibrate` at the command line: one-line refusals, nothing written for a fit unfit to use."""

import hashlib
import uuid

import pytest
import yaml

from rig.cli import main
from rig.experiment.runner import run_experiment
from rig.loading import load_config

PLAN = "configs/loadplans/uarm-basic.yaml"
NOISE = 0.007


def one_line_error(capsys):
    err = capsys.readouterr().err.strip()
    assert err.startswith("rig calibrate: error: ") and "Traceback" not in err
    return err


def test_scripted_mode_writes_the_calibration_and_the_figure(plan, sensor, true_map, synth, tmp_path, capsys):
    rec = synth(plan, sensor, *true_map, NOISE)
    out = tmp_path / "cal.yaml"
    assert main(["calibrate", "--plan", PLAN, "--recording", str(rec), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert out.is_file() and "validation, held-out steps" in text and f"calibration: {out}" in text
    pytest.importorskip("matplotlib")
    assert (tmp_path / "cal.residuals.png").stat().st_size > 10_000


def test_a_dead_channel_is_reported_and_nothing_is_written(plan, sensor, true_map, synth, tmp_path, capsys):
    a, f0 = true_map
    a = a.copy()
    a[5] *= 0.0  # F6's INA is dead: it reads its offset whatever the load
    rec = synth(plan, sensor, a, f0, NOISE)
    out = tmp_path / "cal.yaml"
    assert main(["calibrate", "--plan", PLAN, "--recording", str(rec), "--out", str(out)]) == 2
    assert "ill-conditioned" in one_line_error(capsys)
    assert not out.exists()


def test_rank_deficient_plan_is_refused_before_the_rig_is_touched(tmp_path, capsys):
    plan = tmp_path / "p.yaml"
    plan.write_text("name: p\nsteps:\n" + "".join(f"  - {{mass: {m}, direction: +X}}\n" for m in (0.5, 1)))
    # --backend rig with a bus nobody answers: it would fail to configure, if it got that far
    out = tmp_path / "c.yaml"
    assert main(["calibrate", "--plan", str(plan), "--backend", "rig", "--out", str(out)]) == 2
    err = one_line_error(capsys)
    assert "Fy is never varied" in err and "Mz is never varied" in err and "no heartbeat" not in err
    assert list(tmp_path.iterdir()) == [plan]  # no recording was even started


def test_a_malformed_recording_names_the_line_and_step(plan, sensor, true_map, synth, tmp_path, capsys):
    rec = synth(plan, sensor, *true_map, NOISE)
    lines = rec.read_text().splitlines()
    lines = [ln.replace("# step 20:", "# step 20: 0") if ln.startswith("# step 20:") else ln for ln in lines]
    rec.write_text("\n".join(lines) + "\n")
    assert main(["calibrate", "--plan", PLAN, "--recording", str(rec)]) == 2
    assert "rec.csv: line 23: step 20 header needs 6 finite numbers" in one_line_error(capsys)


def test_rig_run_records_the_calibration_path_and_hash(plan, sensor, true_map, synth, tmp_path):
    out = tmp_path / "cal.yaml"
    rec = synth(plan, sensor, *true_map, NOISE)
    assert main(["calibrate", "--plan", PLAN, "--recording", str(rec), "--out", str(out), "--no-plot"]) == 0
    cfg = load_config()
    can = cfg.bus.can.model_copy(update={"channel": f"run-{uuid.uuid4().hex}"})
    cfg = cfg.model_copy(update={"sensor": cfg.sensor.model_copy(update={"calibration": str(out)}),
                                 "bus": cfg.bus.model_copy(update={"can": can})})
    result = run_experiment(cfg, backend="sim", out=tmp_path / "runs", duration=0.005)
    meta = yaml.safe_load((result.folder / "meta.yaml").read_text())
    assert meta["calibration"] == {"path": str(out.resolve()),
                                   "sha256": hashlib.sha256(out.read_bytes()).hexdigest()}
    assert meta["config"]["sensor"]["calibration"] == str(out)
