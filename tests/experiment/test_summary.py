"""The run summary: Table 4's paper values only beside the paper's own task; no indices for a run that
never controlled."""

from __future__ import annotations

from rig.cli import main
from rig.experiment.table4 import format_table, is_paper_task
from rig.loading import load_config


def test_the_paper_column_is_only_for_the_papers_task():
    cfg = load_config()
    assert is_paper_task(cfg)
    halved = tuple(a * 0.5 for a in cfg.task.disturbance.amplitudes)
    moved = cfg.task.disturbance.model_copy(update={"amplitudes": halved})
    other = cfg.model_copy(update={"task": cfg.task.model_copy(update={"disturbance": moved})})
    assert not is_paper_task(other)
    metrics = {"L2_rad": 0.01, "E_tau_Nms": 0.5, "E_lambda": 0.7}
    assert "0.0759" in format_table({"fs1": metrics})  # the paper's FS1 L2
    plain = format_table({"fs1": metrics}, paper=False)
    assert "paper" not in plain and "0.0759" not in plain and "0.0100" in plain


def test_a_run_that_never_controlled_prints_no_indices(tmp_path, capsys):
    code = main(["run", "--out", str(tmp_path), "--duration", "0.01", "--fault", "silent:node=joint2"])
    out = capsys.readouterr().out
    assert code == 1
    assert "run folder:" in out and "0.0759" not in out
    # a stopped run's row says where it stopped (issue 22 item 4), never indices
    assert out.splitlines()[-1] == "FS1      STOPPED before the first cycle (error)"
