"""Figures 9-12 of the paper from run folders, as PNG, PDF or SVG (matplotlib is an optional extra).

`plot_run`: one run's four figures in its folder, and the loop's timing beside them (timing_plot).
`plot_compare`: the paper compares the five controllers
figure by figure (Figs. 10-12, panels (a)-(e)); here each quantity is one figure with the five overlaid:
joint torque (a panel per joint), force Fx, moment Mz, joint angles (a panel per joint, the reference
dashed). Every axis carries its unit; a title names the figure and the controller(s), never the folder,
which goes into the file's metadata instead (PNG text chunk / PDF Info / SVG metadata).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from rig.errors import RigError
from rig.runlog import RunFolder, read_samples
from rig.runlog.export import RECORD

FORMATS = ("png", "pdf", "svg")
DEFAULT_DPI = 200  # 1280x800 px at the 6.4x4.0 in of a single figure; vector formats ignore it
_SIZE = (6.4, 4.0)  # in
_DEG = 180.0 / np.pi
TIME_LABEL = "Time t (s)"
# one colour per controller, the same in every comparison figure (matplotlib's tab10, colour-blind safe)
_COLORS = {"nn1": "tab:blue", "nn2": "tab:orange", "fs1": "tab:green", "fs2": "tab:red", "nom": "tab:purple"}
PAPER_ORDER = tuple(_COLORS)  # panels (a)-(e) of Figs. 10-12: NN1, NN2, FS1, FS2, NOM


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise RigError(
            "plotting needs matplotlib, an optional extra: install it with "
            "`.venv/bin/pip install -e '.[plot]'` (or `pip install matplotlib`)"
        ) from None
    return plt


def _read(samples: Path) -> dict[str, np.ndarray]:
    """The columns the figures need; a damaged or foreign file is a RigError naming it and the problem."""
    try:
        cols = read_samples(samples)
    except UnicodeDecodeError as exc:
        raise RigError(f"{samples}: not a samples table (not UTF-8 text at byte {exc.start})") from None
    except StopIteration:
        raise RigError(f"{samples}: empty, no header line") from None
    except (ValueError, OSError) as exc:  # read_samples names the bad line
        raise RigError(f"{samples}: cannot be read: {exc}") from None
    return _checked(cols, samples)


def _read_record(path: Path) -> dict[str, np.ndarray]:
    """The columns from the binary record (a run that wrote no CSV, or was killed before writing it)."""
    from rig.runlog.record import RecordError, read_record

    try:
        cols = read_record(path).as_dict()
    except (RecordError, ValueError, OSError) as exc:
        raise RigError(f"{path}: cannot be read: {exc}") from None
    return _checked(cols, path)


def _checked(cols: dict[str, np.ndarray], samples: Path) -> dict[str, np.ndarray]:
    n = _joints(cols)
    needed = ["t", "Fx", "Mz"] + [f"{c}{i}" for i in range(1, n + 1) for c in ("tau", "q", "qd")]
    missing = [c for c in needed if c not in cols]
    if n == 0 or missing:
        raise RigError(f"{samples}: not a run's samples table: no column {(missing or ['tau_d1'])[0]}")
    if len(cols["t"]) < 2:
        raise RigError(f"{samples} holds {len(cols['t'])} samples: nothing to plot")
    return cols


def _joints(cols: Mapping[str, np.ndarray]) -> int:
    return sum(1 for k in cols if k.startswith("tau_d"))


def _samples(folder: Path) -> dict[str, np.ndarray]:
    """The run's columns: from its record samples.bin (every run has one, a killed one too; read at once),
    else from samples.csv (a folder from before the record, or a table of one's own)."""
    record, samples = folder / RECORD, folder / RunFolder.SAMPLES
    if record.is_file():
        return _read_record(record)
    if not samples.is_file():
        raise RigError(f"{folder} is not a run folder: neither {RECORD} (its record) nor {RunFolder.SAMPLES} "
                       "is there")
    return _read(samples)


def check_format(fmt: str, dpi: float) -> None:
    if fmt not in FORMATS:
        raise RigError(f"--format {fmt!r}: expected one of {', '.join(FORMATS)}")
    if not dpi > 0:
        raise RigError(f"--dpi {dpi}: must be positive")


def _metadata(fmt: str, title: str, source: str) -> dict[str, str]:
    """The figure's title and where its data came from, in the keys each format keeps."""
    key = {"png": "Source", "pdf": "Subject", "svg": "Source"}[fmt]
    return {"Title": title, key: source}


class _Writer:
    """Saves figures into one folder in one format, and remembers their paths."""

    def __init__(self, plt, folder: Path, fmt: str, dpi: float, source: str) -> None:
        check_format(fmt, dpi)
        self.plt, self.folder, self.fmt, self.dpi, self.source = plt, folder, fmt, dpi, source
        self.paths: list[Path] = []

    def save(self, fig, stem: str, title: str) -> None:
        path = self.folder / f"{stem}.{self.fmt}"
        fig.tight_layout()
        try:
            fig.savefig(path, format=self.fmt, dpi=self.dpi, metadata=_metadata(self.fmt, title, self.source))
        except OSError as exc:
            raise RigError(f"cannot write {path}: {exc.strerror or exc}") from None
        finally:
            self.plt.close(fig)
        self.paths.append(path)


def _style(ax, ylabel: str, legend: bool = True) -> None:
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if legend:
        ax.legend(fontsize=8)


def plot_run(run_dir: str | Path, fmt: str = "png", dpi: float = DEFAULT_DPI) -> list[Path]:
    """Write fig09_disturbance ... fig12_joint_angles and loop_timing (.png/.pdf/.svg) into the run folder;
    their paths."""
    folder = Path(run_dir)
    check_format(fmt, dpi)
    cols = _samples(folder)
    plt = _pyplot()
    out = _Writer(plt, folder, fmt, dpi, f"run folder {folder.name}")
    t = cols["t"]
    joints = range(1, _joints(cols) + 1)
    who = _controller(folder)

    def single(stem: str, title: str, ylabel: str, series: list[tuple[np.ndarray, str, str]]) -> None:
        fig, ax = plt.subplots(figsize=_SIZE)
        for y, legend, style in series:
            ax.plot(t, y, style, label=legend, linewidth=1.2)
        ax.set_xlabel(TIME_LABEL)
        _style(ax, ylabel)
        full = f"{title}{who}"
        ax.set_title(full, fontsize=10)
        out.save(fig, stem, full)

    single("fig09_disturbance", "Fig. 9 Torque disturbance", "Disturbance τd (N·m)",
           [(cols[f"tau_d{i}"], f"Joint {i}", "-") for i in joints])
    single("fig10_joint_torque", "Fig. 10 Joint torque", "Torque τ (N·m)",
           [(cols[f"tau{i}"], f"Joint {i}", "-") for i in joints])
    fig, (ax_f, ax_m) = plt.subplots(2, 1, sharex=True, figsize=_SIZE)
    ax_f.plot(t, cols["Fx"], "-", linewidth=1.2, color="tab:blue")
    _style(ax_f, "Force Fx (N)", legend=False)
    ax_m.plot(t, cols["Mz"], "-", linewidth=1.2, color="tab:red")
    _style(ax_m, "Moment Mz (N·m)", legend=False)
    ax_m.set_xlabel(TIME_LABEL)
    title = f"Fig. 11 Force and moment{who}"
    ax_f.set_title(title, fontsize=10)
    out.save(fig, "fig11_force_moment", title)
    single("fig12_joint_angles", "Fig. 12 Joint angles", "Joint angle q (°)",
           [(cols[f"q{i}"] * _DEG, f"Joint {i}", "-") for i in joints]
           + [(cols[f"qd{i}"] * _DEG, "Desired" if i == 1 else "_", "k--") for i in joints])
    if "late_us" in cols and "compute_us" in cols:  # the loop's own columns (every run folder since issue 11)
        from . import timing_plot

        title = f"Loop timing{who}"
        out.save(timing_plot.draw(plt, cols, *timing_plot.timing(folder), title), timing_plot.STEM, title)
    return out.paths


def _controller(folder: Path) -> str:
    """' — FS1' from the folder's meta.yaml, or '' when it does not say."""
    import yaml

    try:
        meta = yaml.safe_load((folder / RunFolder.META).read_text(encoding="utf-8"))
        name = meta.get("controller") if isinstance(meta, dict) else None
    except (OSError, yaml.YAMLError):
        name = None
    return f" — {str(name).upper()}" if name else ""


def plot_compare(runs: Mapping[str, str | Path], out_dir: str | Path, fmt: str = "png",
                 dpi: float = DEFAULT_DPI) -> list[Path]:
    """Figs. 10-12 with the runs overlaid (controller name -> run folder), into out_dir; their paths."""
    check_format(fmt, dpi)
    order = sorted(runs, key=lambda n: PAPER_ORDER.index(n) if n in PAPER_ORDER else len(PAPER_ORDER))
    data = {name: _samples(Path(runs[name])) for name in order}
    if not data:
        raise RigError("nothing to compare: no run folders")
    n = min(_joints(c) for c in data.values())
    plt = _pyplot()
    folder = Path(out_dir)
    source = "run folders " + ", ".join(f"{name}: {Path(runs[name]).name}" for name in order)
    out = _Writer(plt, folder, fmt, dpi, source)
    names = ", ".join(name.upper() for name in data)
    tall = (_SIZE[0], 2.0 + 1.6 * n)

    def per_joint(stem: str, title: str, ylabel: str, column: str, scale: float,
                  reference: Callable[[int], str] | None = None) -> None:
        fig, axes = plt.subplots(n, 1, sharex=True, figsize=tall, squeeze=False)
        for i, ax in enumerate(axes[:, 0], start=1):
            for name, cols in data.items():
                ax.plot(cols["t"], cols[f"{column}{i}"] * scale, "-", linewidth=1.0, label=name.upper(),
                        color=_COLORS.get(name))
            if reference is not None:
                first = next(iter(data.values()))  # the reference is the same trajectory for all five
                ax.plot(first["t"], first[reference(i)] * scale, "k--", linewidth=0.9, label="Desired")
            _style(ax, f"Joint {i}: {ylabel}", legend=i == 1)
        axes[-1, 0].set_xlabel(TIME_LABEL)
        full = f"{title}: {names}"
        axes[0, 0].set_title(full, fontsize=10)
        out.save(fig, stem, full)

    def single(stem: str, title: str, ylabel: str, column: str) -> None:
        fig, ax = plt.subplots(figsize=_SIZE)
        for name, cols in data.items():
            ax.plot(cols["t"], cols[column], "-", linewidth=1.0, label=name.upper(), color=_COLORS.get(name))
        ax.set_xlabel(TIME_LABEL)
        _style(ax, ylabel)
        full = f"{title}: {names}"
        ax.set_title(full, fontsize=10)
        out.save(fig, stem, full)

    per_joint("compare_fig10_joint_torque", "Fig. 10 Joint torque", "τ (N·m)", "tau", 1.0)
    single("compare_fig11_force", "Fig. 11 Force", "Force Fx (N)", "Fx")
    single("compare_fig11_moment", "Fig. 11 Moment", "Moment Mz (N·m)", "Mz")
    per_joint("compare_fig12_joint_angles", "Fig. 12 Joint angles", "q (°)", "q", _DEG,
              reference=lambda i: f"qd{i}")
    return out.paths
