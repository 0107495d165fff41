"""meta.yaml names the bus a run used (issue 25 item 5): a simulated run's config says uarm-sim, the
in-process interface the host opened, not the file's `virtual`; `rig run --help` says so too."""

from __future__ import annotations

import yaml

from rig.cli import main
from rig.runlog import RunFolder


def test_a_simulated_run_records_the_uarm_sim_interface(tmp_path, capsys):
    assert main(["run", "--out", str(tmp_path), "--duration", "0.05", "--outputs", "none"]) == 0
    (folder,) = list(tmp_path.iterdir())
    meta = yaml.safe_load((folder / RunFolder.META).read_text())
    assert meta["backend"] == "sim"
    assert meta["config"]["bus"]["can"]["interface"] == "uarm-sim"


def test_run_help_names_the_simulated_interface(capsys):
    assert main(["run", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "uarm-sim" in text and "python-can virtual" not in text
