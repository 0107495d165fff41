"""A PNG of the residuals per axis, in % of full scale, fit and validation samples side by side."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rig.sensor.equations import WRENCH_AXES

from .analysis import Result


def plot_residuals(result: Result, path: str | Path) -> Path:
    """Write the figure; raises RigError naming how to install matplotlib when it is missing."""
    from rig.experiment.plots import _pyplot  # the one place that knows how matplotlib is set up

    plt = _pyplot()
    s, v = result.samples, result.validation
    fit_steps = s.steps[~s.validation]
    fig, axes = plt.subplots(6, 1, figsize=(9, 11), sharex=True)
    for i, ax in enumerate(axes):
        ax.plot(fit_steps, result.fit_residuals[:, i] / result.fs[i] * 100, ".", ms=2, label="fit")
        if v.residuals is not None:
            ax.plot(v.steps, v.residuals[:, i] / result.fs[i] * 100, ".", ms=2, label=v.method)
        for steps, e in ((fit_steps, result.fit_residuals), (v.steps, v.residuals)):
            if e is not None:  # each step's mean: a systematic misfit shows here, not in the noise
                u = np.unique(steps)
                ax.plot(u, [e[steps == k, i].mean() / result.fs[i] * 100 for k in u], "k_", ms=8)
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_ylabel(f"{WRENCH_AXES[i]} % FS")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("step (0: tare)")
    axes[-1].set_xticks(np.unique(s.steps)[:: max(1, len(np.unique(s.steps)) // 20)])
    fig.suptitle("calibration residuals per sample, C F + b - W (bars: each step's mean)")
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
