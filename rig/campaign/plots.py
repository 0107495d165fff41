"""A campaign's PNGs: box plots of the indices, the ranking chart, and rig tune's Pareto front."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from rig.errors import RigError
from rig.experiment.table4 import LABELS

from .store import INDICES

UNITS = {"L2_rad": "rad", "E_tau_Nms": "N·m·s", "E_lambda": "N·s + N·m·s"}


class PlotsUnavailable(RigError):
    pass


def _plt():
    from rig.experiment.plots import _pyplot  # the one place that picks the backend and says what to install

    try:
        return _pyplot()
    except RigError as exc:
        raise PlotsUnavailable(str(exc)) from None


def plot_boxes(rows: list[dict[str, Any]], controllers: list[str], path: Path) -> Path:
    """One panel per index, one box per controller, over the runs that completed."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(INDICES), figsize=(4.2 * len(INDICES), 4.0))
    for ax, k in zip(axes, INDICES, strict=True):
        data = [np.array([r[k] for r in rows if r["controller"] == c and r["ok"] == 1 and r[k] is not None],
                         dtype=float) for c in controllers]
        ax.boxplot(data, whis=(2.5, 97.5), showfliers=True)
        ax.set_xticks(range(1, len(controllers) + 1), [LABELS.get(c, c) for c in controllers])
        ax.set_title(f"{k} [{UNITS[k]}]")
        ax.grid(True, axis="y", alpha=0.3)
    fig.suptitle("per controller over the campaign (whiskers: 2.5-97.5 %)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_ranking(stats: dict[str, Any], controllers: list[str], path: Path) -> Path:
    """P(ranks first) per index, grouped by controller."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 4.0))
    width = 0.8 / len(INDICES)
    x = np.arange(len(controllers))
    for i, k in enumerate(INDICES):
        ax.bar(x + (i - (len(INDICES) - 1) / 2) * width, [stats["p_first"][k][c] for c in controllers],
               width, label=k)
    ax.set_xticks(x, [LABELS.get(c, c) for c in controllers])
    ax.set_ylim(0, 1)
    ax.set_ylabel("P(ranks first)")
    ax.set_title(f"how often each controller is best, over {stats['scenarios_ranked']} scenarios")
    ax.legend()
    ax.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_pareto(points: np.ndarray, front: np.ndarray, labels: tuple[str, str], path: Path,
                baseline: tuple[float, float] | None = None,
                chosen: tuple[float, float] | None = None) -> Path:
    """Every trial's two objectives, the Pareto front joined, the base gains and the chosen trial marked."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    if len(points):
        ax.scatter(points[:, 0], points[:, 1], s=14, color="0.6", label="trials")
    if len(front):
        order = np.argsort(front[:, 0])
        ax.plot(front[order, 0], front[order, 1], "o-", color="C0", label="Pareto front")
    if baseline is not None:
        ax.scatter([baseline[0]], [baseline[1]], marker="s", s=60, color="C3", label="base gains (Table 3)",
                   zorder=5)
    if chosen is not None:
        ax.scatter([chosen[0]], [chosen[1]], marker="*", s=160, color="C2", label="chosen", zorder=6)
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
