"""Figures 9-12 from a run folder and the five controllers overlaid, in PNG, PDF and SVG, and clear errors
when they cannot be drawn. The figures' axes are read from the real matplotlib figures as they are saved."""

from __future__ import annotations

import builtins
import re
import struct

import pytest

from rig.cli import main
from rig.errors import RigError
from rig.experiment import plots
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


def test_rig_plot_draws_the_four_figures_and_the_loops_timing(run_dir, capsys):
    pytest.importorskip("matplotlib")
    assert main(["plot", str(run_dir)]) == 0
    out = capsys.readouterr().out
    names = ["fig09_disturbance.png", "fig10_joint_torque.png", "fig11_force_moment.png",
             "fig12_joint_angles.png", "loop_timing.png"]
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
    assert "is not a run folder: neither samples.bin (its record) nor samples.csv" in capsys.readouterr().err


def test_a_killed_run_plots_from_its_record(tmp_path, capsys):
    """issue 25 item 5: a run killed before its end has samples.bin and no samples.csv; rig plot draws
    from the record (the same columns; rig export is not needed first)."""
    pytest.importorskip("matplotlib")
    code = main(["run", "--out", str(tmp_path), "--duration", "0.2", "--outputs", "none"])
    assert code == 0, capsys.readouterr().err
    (folder,) = list(tmp_path.iterdir())
    (folder / "stop.json").unlink()  # as a SIGKILL leaves it: no stop, no CSV, the record whole
    assert not (folder / "samples.csv").exists()
    assert main(["plot", str(folder)]) == 0
    out = capsys.readouterr().out
    assert f"figure: {folder / 'fig12_joint_angles.png'}" in out
    assert (folder / "fig12_joint_angles.png").read_bytes().startswith(PNG_MAGIC)


@pytest.fixture
def saved(monkeypatch):
    """[(file stem, [(title, xlabel, ylabel, [line labels])] per axes)] of every figure as it is saved."""
    out = []
    real = plots._Writer.save

    def save(self, fig, stem, title):
        out.append((stem, [(ax.get_title(), ax.get_xlabel(), ax.get_ylabel(),
                            [ln.get_label() for ln in ax.get_lines()]) for ax in fig.axes]))
        real(self, fig, stem, title)

    monkeypatch.setattr(plots._Writer, "save", save)
    return out


UNIT = re.compile(r"\((N|N·m|°|s)\)")  # every axis label ends in its unit


def test_every_axis_has_its_unit_and_no_title_names_the_folder(run_dir, saved):
    pytest.importorskip("matplotlib")
    plot_run(run_dir, "svg")
    stems = [stem for stem, _ in saved]
    assert stems == ["fig09_disturbance", "fig10_joint_torque", "fig11_force_moment", "fig12_joint_angles",
                     "loop_timing"]
    loop = saved.pop()[1]  # its own axes: below
    assert [ylabel for _, _, ylabel, _ in loop] == ["Cycle start lateness (µs)", "Compute per cycle (µs)",
                                                    "Cycles", "Cycles"]
    assert [xlabel.split(" (")[0] for _, xlabel, _, _ in loop] == ["Time t", "Time t", "Cycle start lateness",
                                                                   "Compute per cycle"]
    for stem, axes in saved:
        for title, xlabel, ylabel, _ in axes:
            assert UNIT.search(ylabel), (stem, ylabel)
            assert run_dir.name not in title and xlabel in ("", "Time t (s)")  # shared x: on the bottom
        assert axes[-1][1] == "Time t (s)" and axes[0][0].startswith("Fig. ") and axes[0][0].endswith("NN1")
    (fig11,) = [a for s, a in saved if s == "fig11_force_moment"]
    assert [ylabel for _, _, ylabel, _ in fig11] == ["Force Fx (N)", "Moment Mz (N·m)"]  # split by unit
    assert (run_dir / "fig11_force_moment.svg").read_text().lstrip().startswith("<?xml")


def test_the_format_dpi_and_metadata_of_the_files(run_dir):
    pytest.importorskip("matplotlib")
    from PIL import Image  # matplotlib's own dependency

    assert main(["plot", str(run_dir), "--dpi", "100"]) == 0
    png = run_dir / "fig10_joint_torque.png"
    width, height = struct.unpack(">II", png.read_bytes()[16:24])  # the IHDR chunk
    assert (width, height) == (640, 400)  # 6.4 x 4.0 in at 100 dpi
    with Image.open(png) as im:
        assert im.text["Title"] == "Fig. 10 Joint torque — NN1" and run_dir.name in im.text["Source"]
    assert main(["plot", str(run_dir), "--format", "pdf"]) == 0
    pdf = (run_dir / "fig12_joint_angles.pdf").read_bytes()
    assert pdf.startswith(b"%PDF") and run_dir.name.encode() in pdf  # the folder is in /Subject


def test_rig_compare_plot_overlays_the_five_in_the_papers_order_as_pdf(tmp_path, capsys, saved):
    pytest.importorskip("matplotlib")
    assert main(["compare", "--plot", "--format", "pdf", "--duration", "0.2", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    paths = [line.removeprefix("figure: ") for line in out.splitlines() if line.startswith("figure: ")]
    stems = ["compare_fig10_joint_torque", "compare_fig11_force", "compare_fig11_moment",
             "compare_fig12_joint_angles"]
    assert [p.rsplit("/", 1)[1] for p in paths] == [f"{s}.pdf" for s in stems]
    runs = [line.split(": ")[1].split(" ")[0] for line in out.splitlines()
            if re.match(r"^(nn1|nn2|fs1|fs2|nom): ", line)]
    assert len(runs) == 5
    for path in paths:
        data = open(path, "rb").read()
        assert data.startswith(b"%PDF") and all(r.rsplit("/", 1)[1].encode() in data for r in runs)
    five = ["NN1", "NN2", "FS1", "FS2", "NOM"]
    assert [s for s, _ in saved] == stems
    for stem, axes in saved:
        assert len(axes) == (3 if "joint" in stem else 1)  # a panel per joint
        for title, _, ylabel, lines in axes:
            assert UNIT.search(ylabel) and (not title or title.endswith(": NN1, NN2, FS1, FS2, NOM"))
            assert lines == five + (["Desired"] if "angles" in stem else [])


def test_the_timing_figures_lateness_bars_are_the_metrics_histogram(run_dir, monkeypatch):
    """The distribution drawn is metrics.json's late_us_histogram, bin for bin (one implementation)."""
    pytest.importorskip("matplotlib")
    import json

    heights = {}
    real = plots._Writer.save

    def save(self, fig, stem, title):
        heights[stem] = [[p.get_height() for p in ax.patches] for ax in fig.axes]
        real(self, fig, stem, title)

    monkeypatch.setattr(plots._Writer, "save", save)
    plot_run(run_dir)
    metrics = json.loads((run_dir / "metrics.json").read_text(encoding="utf-8"))
    late_bars = heights["loop_timing"][2]
    assert late_bars == [float(c) for c in metrics["late_us_histogram"]["counts"]]
    assert sum(heights["loop_timing"][3]) == metrics["cycles"]  # compute: every cycle in some bin
