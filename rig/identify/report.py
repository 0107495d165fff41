"""The report PNG: measured against predicted commanded torque per joint, with the residual."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rig.experiment.plots import _pyplot

from .pipeline import Result, Validation

REPORT_FILE = "identify.png"


def plot(result: Result, validation: Validation | None, folder: str | Path) -> Path:
    """On the validation run when there is one, else on the (first) identification record."""
    plt = _pyplot()
    if validation is not None:
        t, measured, predicted = validation.t, validation.measured, validation.predicted
        title = f"validation on {validation.folder.name}"
    else:
        d = result.data[0]
        t = np.arange(d.target.shape[0]) * result.recordings[0].dt
        measured, predicted = d.target, result.predict(d)
        title = f"fit on {result.recordings[0].name} (no --validate run: not an independent check)"
    joints = [j.name for j in result.recordings[0].cfg.joints]
    n = len(joints)
    fig, axes = plt.subplots(2, n, figsize=(5 * n, 6), sharex=True, squeeze=False)
    for i, name in enumerate(joints):
        rms = float(np.sqrt(np.mean(measured[:, i] ** 2)))
        err = predicted[:, i] - measured[:, i]
        rel = float(np.sqrt(np.mean(err ** 2))) / rms if rms > 0 else float("nan")
        top, bottom = axes[0, i], axes[1, i]
        top.plot(t, measured[:, i], label="measured (commanded)", lw=1.0)
        top.plot(t, predicted[:, i], label="predicted (identified)", lw=1.0, ls="--")
        top.set_title(f"{name}: RMS error {100 * rel:.2f} % of RMS torque")
        top.set_ylabel("torque [N·m]")
        bottom.plot(t, err, lw=0.8, color="tab:red")
        bottom.set_ylabel("predicted − measured [N·m]")
        bottom.set_xlabel("t [s]")
        top.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    path = Path(folder) / REPORT_FILE
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
