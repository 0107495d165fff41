"""Figures 9-12 of the paper from a run folder (matplotlib is an optional extra)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rig.errors import RigError
from rig.runlog import RunFolder, read_samples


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
    n = sum(1 for k in cols if k.startswith("tau_d"))
    needed = ["t", "Fx", "Mz"] + [f"{c}{i}" for i in range(1, n + 1) for c in ("tau", "q", "qd")]
    missing = [c for c in needed if c not in cols]
    if n == 0 or missing:
        raise RigError(f"{samples}: not a run's samples table: no column {(missing or ['tau_d1'])[0]}")
    if len(cols["t"]) < 2:
        raise RigError(f"{samples} holds {len(cols['t'])} samples: nothing to plot")
    return cols


def plot_run(run_dir: str | Path) -> list[Path]:
    """Write fig09_disturbance.png ... fig12_joint_angles.png into the run folder; return their paths."""
    folder = Path(run_dir)
    samples = folder / RunFolder.SAMPLES
    if not samples.is_file():
        raise RigError(f"{folder} is not a run folder: {RunFolder.SAMPLES} is missing")
    cols = _read(samples)
    plt = _pyplot()
    t = cols["t"]
    n = sum(1 for k in cols if k.startswith("tau_d"))
    joints = range(1, n + 1)
    label = folder.name
    out: list[Path] = []

    def figure(name: str, title: str, ylabel: str, series: list[tuple[np.ndarray, str, str]]) -> None:
        fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=120)
        for y, legend, style in series:
            ax.plot(t, y, style, label=legend, linewidth=1.2)
        ax.set_xlabel("Time (s)")
        ax.set_ylabel(ylabel)
        ax.set_title(f"{title} — {label}", fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        path = folder / name
        fig.savefig(path)
        plt.close(fig)
        out.append(path)

    figure("fig09_disturbance.png", "Fig. 9 torque disturbance", "Disturbance (N·m)",
           [(cols[f"tau_d{i}"], f"Joint {i}", "-") for i in joints])
    figure("fig10_joint_torque.png", "Fig. 10 joint torque", "Torque (N·m)",
           [(cols[f"tau{i}"], f"Joint {i}", "-") for i in joints])
    figure("fig11_force_moment.png", "Fig. 11 force and moment", "Force and moment",
           [(cols["Fx"], "Force Fx (N)", "-"), (cols["Mz"], "Moment Mz (N·m)", "-")])
    deg = 180.0 / np.pi
    figure("fig12_joint_angles.png", "Fig. 12 joint angles", "Joint angles (°)",
           [(cols[f"q{i}"] * deg, f"Joint {i}", "-") for i in joints]
           + [(cols[f"qd{i}"] * deg, "Desired" if i == 1 else "_", "k--") for i in joints])
    return out
