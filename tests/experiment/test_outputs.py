"""Which files a run writes is a choice (issue 25 item 4): run.outputs or `rig run --outputs`; the record
samples.bin (and meta.yaml, metrics.json, stop.json, robot.urdf) always, CSV, .mat and the bus trace as
chosen, and nothing reserved on disk for a file left out."""

from __future__ import annotations

import json

import pytest
import yaml

from rig.cli import main
from rig.runlog import RunFolder
from rig.runlog.export import export_run
from rig.runlog.space import needs

DURATION = "0.2"  # s: 201 cycles; each file is written or not whatever the length
ALWAYS = {RunFolder.META, RunFolder.METRICS, RunFolder.STOP, "samples.bin", "robot.urdf"}
CHOSEN = {"csv": {RunFolder.SAMPLES}, "mat": {RunFolder.MAT}, "trace": {RunFolder.TRACE, RunFolder.CATALOGUE}}


def _run(tmp_path, *extra: str) -> tuple[int, set[str], dict]:
    code = main(["run", "--out", str(tmp_path), "--duration", DURATION, *extra])
    (folder,) = list(tmp_path.iterdir())
    meta = yaml.safe_load((folder / RunFolder.META).read_text())
    return code, {p.name for p in folder.iterdir()}, meta


@pytest.mark.parametrize("outputs", ["none", "csv", "mat,trace", "csv,mat,trace"])
def test_a_run_writes_the_record_and_what_was_chosen(tmp_path, capsys, outputs):
    code, files, meta = _run(tmp_path, "--outputs", outputs)
    assert code == 0, capsys.readouterr().err
    chosen = [] if outputs == "none" else outputs.split(",")
    assert files == ALWAYS.union(*(CHOSEN[o] for o in chosen))  # no .reserve-* left over either
    assert list(meta["config"]["run"]["outputs"]) == chosen  # the run says what it wrote


def test_the_default_is_what_every_run_wrote_before(tmp_path, capsys):
    code, files, meta = _run(tmp_path)
    assert code == 0, capsys.readouterr().err
    assert files == ALWAYS | CHOSEN["csv"] | CHOSEN["mat"] | CHOSEN["trace"]
    assert meta["config"]["run"]["outputs"] == ["csv", "mat", "trace"]


def test_the_config_key_chooses_and_rig_export_makes_the_rest_later(tmp_path, capsys):
    config = tmp_path / "quiet.yaml"
    from rig.config import DEFAULT_CONFIG

    config.write_text(f"base: {DEFAULT_CONFIG}\nrun:\n  outputs: []\n")
    out = tmp_path / "runs"
    code = main(["run", "--config", str(config), "--out", str(out), "--duration", DURATION])
    assert code == 0, capsys.readouterr().err
    (folder,) = list(out.iterdir())
    assert {p.name for p in folder.iterdir()} == ALWAYS
    csv, mat, rows = export_run(folder)
    assert rows == 201 and csv.is_file() and mat.is_file()
    assert json.loads((folder / RunFolder.METRICS).read_text())["cycles"] == 201


def test_the_disk_check_counts_only_the_chosen_files():
    from rig.loading import load_config

    cfg = load_config()
    none = cfg.model_copy(update={"run": cfg.run.model_copy(update={"outputs": ()})})
    assert {"samples.csv", "samples.mat", "bus.log"} <= needs(cfg, 1000).files.keys()
    assert not {"samples.csv", "samples.mat", "bus.log"} & needs(none, 1000).files.keys()
    assert "samples.bin" in needs(none, 1000).files


def test_a_bad_outputs_value_is_one_line(tmp_path, capsys):
    assert main(["run", "--out", str(tmp_path), "--outputs", "csv,pdf"]) == 2
    err = capsys.readouterr().err
    assert "argument --outputs: 'csv,pdf': expected a comma-separated list of csv, mat, trace, figures" in err
    assert not tmp_path.exists() or not any(tmp_path.iterdir())


def test_samples_csv_names_its_units_and_counts_cycles_in_integers(tmp_path, capsys):
    """issue 25 item 5: the header says each column's unit, `cycle` is 0, 1, 2 (not 0.0), and the readers
    still key the columns by name."""
    from rig.experiment.row import columns
    from rig.runlog import read_samples
    from rig.runlog.export import INT_COLS

    assert [c.name for c in columns(3)[:INT_COLS]] == ["cycle"]  # what INT_COLS stands for
    code, files, _ = _run(tmp_path, "--outputs", "csv")
    assert code == 0, capsys.readouterr().err
    (folder,) = list(tmp_path.iterdir())
    lines = (folder / RunFolder.SAMPLES).read_text(encoding="utf-8").splitlines()
    header = lines[0].split(",")
    assert header[:3] == ["cycle", "t [s]", "q1 [rad]"]
    assert "tau1 [N·m]" in header and "lambda1 [N]" in header and "Mz [N·m]" in header
    assert "drive_enabled1" in header  # a flag: no unit
    assert [line.split(",", 1)[0] for line in lines[1:4]] == ["0", "1", "2"]
    cols = read_samples(folder / RunFolder.SAMPLES)
    assert list(cols)[:3] == ["cycle", "t", "q1"] and cols["cycle"][-1] == 200.0
