"""Table 4 of the paper and ours side by side."""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping

from rig.config import RigConfig
from rig.names import CONTROLLERS
from rig.runlog import StopReason

from .stopped import summary

LABELS = {"nom": "Nominal", "nn1": "NN1", "nn2": "NN2", "fs1": "FS1", "fs2": "FS2"}

# Table 4 (mean of five experiments): L2[x] printed in "m", E[tau] in "N ms", E[lambda] in "N s".
PAPER = {
    "nom": (0.1031, 0.6508, 0.1506),
    "nn1": (0.0780, 0.6564, 0.1435),
    "nn2": (0.1026, 0.4318, 0.1156),
    "fs1": (0.0759, 0.5865, 0.1136),
    "fs2": (0.0899, 0.5182, 0.1061),
}

# The keys of rig.model.indices.performance_indices that go in the table, with their units.
OURS = (("L2_rad", "rad"), ("E_tau_Nms", "N·m·s"), ("E_lambda", "N·s, N·m·s"))


def format_row(name: str, metrics: Mapping[str, float], paper: bool = True) -> str:
    cells = [f"{LABELS[name]:<8}"]
    for (key, _), p in zip(OURS, PAPER[name], strict=True):
        value = metrics.get(key, float("nan"))
        cells.append(f"{value:>10.4f} {p:>8.4f}" if paper else f"{value:>19.4f}")
    return " ".join(cells)


def header(paper: bool = True) -> str:
    cols = [f"{'':<8}"]
    for key, unit in OURS:
        cols.append(f"{key + ' [' + unit + ']':>19}")
    if not paper:
        return " ".join(cols)
    sub = [f"{'':<8}"] + [f"{'ours':>10} {'paper':>8}"] * len(OURS)
    return " ".join(cols) + "\n" + " ".join(sub)


def format_table(results: Mapping[str, Mapping[str, float]], paper: bool = True,
                 stopped: Mapping[str, StopReason] | None = None) -> str:
    """Ours, with the paper's values beside them when `paper` (only the paper's own task compares); a run
    in `stopped` (it did not complete) has "STOPPED at t = ... s (check)" for its row, never indices."""
    stopped = stopped or {}
    lines = [header(paper)]
    for name in CONTROLLERS:
        if name in stopped:
            lines.append(f"{LABELS[name]:<8} {summary(stopped[name])}")
        elif name in results:
            lines.append(format_row(name, results[name], paper))
    return "\n".join(lines)


def is_paper_task(cfg: RigConfig) -> bool:
    """The run is the paper's Section 7 experiment: the default config's task (rule, trajectory,
    disturbance, λd) exactly; anything else has no Table 4 to stand beside."""
    from rig.loading import load_config

    return cfg.task == _default_task(load_config)


@functools.lru_cache(maxsize=1)
def _default_task(load: Callable[[], RigConfig]) -> object:
    return load().task
