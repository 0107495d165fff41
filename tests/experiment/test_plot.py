"""Figures 9-12 from a run folder, and clear errors when they cannot be drawn."""

from __future__ import annotations

import builtins

import pytest

from rig.cli import main
from rig.errors import RigError
from rig.experiment.plots import plot_run
from rig.experiment.runner import run_experiment
from rig.loading import load_config

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    base = load_config()
    cfg = base.model_copy(update={"bus": base.bus.model_copy(update={
        "can": base.bus.can.model_copy(update={"channel": "exp-plot"})})})
    return run_experiment(cfg, controller="nn1", out=tmp_path_factory.mktemp("plot"), duration=0.2).folder


def test_rig_plot_draws_the_four_figures(run_dir, capsys):
    pytest.importorskip("matplotlib")
    assert main(["plot", str(run_dir)]) == 0
    out = capsys.readouterr().out
    names = ["fig09_disturbance.png", "fig10_joint_torque.png", "fig11_force_moment.png",
             "fig12_joint_angles.png"]
    for name in names:
        path = run_dir / name
        assert f"figure: {path}" in out
        data = path.read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 10_000  # a drawn figure, not an empty canvas


def test_missing_matplotlib_says_how_to_install_it(run_dir, monkeypatch):
    real_import = builtins.__import__

    def no_matplotlib(name, *args, **kwargs):
        if name.startswith("matplotlib"):
            raise ImportError("No module named 'matplotlib'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_matplotlib)
    with pytest.raises(RigError, match=r"pip install -e '\.\[plot\]'"):
        plot_run(run_dir)


def test_not_a_run_folder(tmp_path, capsys):
    assert main(["plot", str(tmp_path)]) == 2
    assert "is not a run folder: samples.csv is missing" in capsys.readouterr().err
