"""The loop's timing figure of a run (loop_timing.png/.pdf/.svg beside Figures 9-12): how late each cycle
began and how much CPU it took, per cycle and as distributions.

Four panels: lateness over t and compute over t (µs), with the frame window (a cycle later than it is an
overrun) and the period marked; below each, its histogram over the bins of metrics.json's
late_us_histogram (rig.experiment.lateness: log-spaced, a quarter decade wide), counts on a log axis so
the rare late cycles that matter show beside the many on time. A lockstep run's lateness is all zero
(its first bin, below 1 µs).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from rig.runlog import RunFolder

from .lateness import FLOOR_US, PER_DECADE, histogram

STEM = "loop_timing"
_DEFAULT_TIMING = (1e-3, 0.8)  # 1 kHz and its frame window, for a folder whose meta.yaml is unreadable


def timing(folder: Path) -> tuple[float, float]:
    """(period in s, deadline_fraction) from the run's meta.yaml config."""
    import yaml

    try:
        meta = yaml.safe_load((folder / RunFolder.META).read_text(encoding="utf-8"))
        t = meta["config"]["timing"]
        return 1.0 / float(t["rate_hz"]), float(t["deadline_fraction"])
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError, ZeroDivisionError):
        return _DEFAULT_TIMING


def _bars(ax: Any, values: np.ndarray, period: float, fraction: float, color: str, label: str) -> None:
    """The histogram as bars on a log x axis; the first bin (below 1 µs) drawn a quarter decade wide."""
    h = histogram(values, period, fraction)
    edges = np.asarray(h["edges_us"])
    step = 10 ** (1 / PER_DECADE)
    lefts = np.concatenate([[FLOOR_US / step], edges])
    rights = np.concatenate([edges, [edges[-1] * step]])
    counts = np.asarray(h["counts"], dtype=float)
    ax.bar(lefts, counts, width=rights - lefts, align="edge", color=color, edgecolor="white", linewidth=0.4)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_ylim(bottom=0.7)
    ax.set_xlabel(f"{label} (µs; first bar: below {FLOOR_US:g} µs)")
    ax.set_ylabel("Cycles")
    ax.grid(True, which="major", alpha=0.3)


def draw(plt: Any, cols: Mapping[str, np.ndarray], period: float, fraction: float, title: str) -> Any:
    """The figure (not saved): per-cycle panels above, distributions below."""
    t, late, compute = cols["t"], cols["late_us"], cols["compute_us"]
    window_us, period_us = fraction * period * 1e6, period * 1e6
    fig, axes = plt.subplots(2, 2, figsize=(9.6, 6.0))
    (ax_late, ax_cpu), (hist_late, hist_cpu) = axes
    ax_late.plot(t, late, ".", markersize=1.5, color="tab:blue")
    ax_late.axhline(window_us, color="tab:red", linestyle="--", linewidth=0.9,
                    label=f"window {window_us:g} µs (overrun above)")
    ax_late.set_ylabel("Cycle start lateness (µs)")
    ax_late.legend(fontsize=7, loc="upper right")
    ax_cpu.plot(t, compute, ".", markersize=1.5, color="tab:green")
    ax_cpu.axhline(period_us, color="k", linestyle=":", linewidth=0.9, label=f"period {period_us:g} µs")
    ax_cpu.set_ylabel("Compute per cycle (µs)")
    ax_cpu.legend(fontsize=7, loc="upper right")
    for ax in (ax_late, ax_cpu):
        ax.set_xlabel("Time t (s)")
        ax.grid(True, alpha=0.3)
    _bars(hist_late, late, period, fraction, "tab:blue", "Cycle start lateness")
    hist_late.axvline(window_us, color="tab:red", linestyle="--", linewidth=0.9)
    _bars(hist_cpu, compute, period, fraction, "tab:green", "Compute per cycle")
    hist_cpu.axvline(period_us, color="k", linestyle=":", linewidth=0.9)
    fig.suptitle(title, fontsize=10)
    return fig
