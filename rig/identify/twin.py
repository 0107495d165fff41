"""The twin check: a recorded run again on the simulated rig whose plant is the identified arm.

The same config (the controllers' nominal model, the task, the seed, the duration) with `plant:` replaced
by the identified arm's factors, friction and torque constants (rig.identify.output.plant_of); an
excitation run (excitation.yaml in its folder) is run again as an excitation, any other run as the
experiment under its controller. The two runs' Table 4 indices side by side, their difference, and the
trajectories overlaid (twin.png) land in the twin's run folder beside an ordinary run's files.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from rig.experiment.table4 import OURS
from rig.loading import config_from_dict
from rig.runlog.record import RecordError, read_record
from rig.yamlfile import read_yaml

from . import output
from .excite import read_excitation, run_excitation
from .recording import EXCITATION_FILE, IdentifyError

TWIN_FILE = "twin.yaml"
PLOT_FILE = "twin.png"


@dataclass(frozen=True)
class TwinResult:
    recorded: Path
    twin: Path
    ok: bool  # the twin run completed
    stop_line: str
    indices: dict[str, tuple[float, float]]  # Table 4 key -> (recorded, twin)

    def rows(self) -> list[tuple[str, float, float, float, float]]:
        """(key, recorded, twin, twin − recorded, relative difference)."""
        out = []
        for key, _ in OURS:
            a, b = self.indices.get(key, (float("nan"), float("nan")))
            out.append((key, a, b, b - a, (b - a) / a if a else float("nan")))
        return out


def _recorded(folder: Path) -> tuple[Any, dict[str, Any], dict[str, Any], dict[str, Any]]:
    where = str(folder)
    meta = read_yaml(folder / "meta.yaml", "run", IdentifyError)
    try:
        cfg = config_from_dict(meta["config"], f"{where}/meta.yaml config")
        stop = json.loads((folder / "stop.json").read_text(encoding="utf-8"))
        metrics = json.loads((folder / "metrics.json").read_text(encoding="utf-8"))
    except (KeyError, TypeError):
        raise IdentifyError(f"{where}/meta.yaml: no config section") from None
    except (OSError, ValueError) as exc:
        raise IdentifyError(f"{where}: not a finished run folder ({exc})") from None
    if not stop.get("ok"):
        raise IdentifyError(f"{where}: the run stopped early ({stop.get('message') or stop.get('reason')}); "
                            "its indices are of a partial run, there is nothing to compare")
    return cfg, meta, stop, metrics


def run_twin(run_dir: str | Path, identified: str | Path, *, out: str | Path = "runs",
             progress: Any = None, as_nominal: bool = False) -> TwinResult:
    """`as_nominal`: the identified arm as the controllers' nominal model instead, the recorded run's
    simulated plant kept (what the identification buys a model-based controller, on the simulator)."""
    folder = Path(run_dir)
    if not folder.is_dir():
        raise IdentifyError(f"{folder}: not a run folder")
    cfg, meta, stop, metrics = _recorded(folder)
    if as_nominal and meta.get("backend") != "sim":
        raise IdentifyError(f"{folder}: --as-nominal keeps the run's simulated plant: a run of the simulated "
                            f"rig is needed (this one ran on {meta.get('backend')})")
    make = output.nominal_of if as_nominal else output.plant_of
    twin_cfg = make(cfg, output.read(identified))
    seed = meta.get("seed")
    if (folder / EXCITATION_FILE).exists():
        exc, rec = read_excitation(folder / EXCITATION_FILE)
        try:
            kwargs = {k: float(rec[k]) for k in ("approach", "settle", "bandwidth_hz")}
            periods = int(rec["periods"])
        except (KeyError, TypeError, ValueError) as exc_:
            raise IdentifyError(f"{folder}/{EXCITATION_FILE}: {exc_}") from None
        result = run_excitation(twin_cfg, exc, periods=periods, backend="sim", out=out, seed=seed,
                                progress=progress, **kwargs)
    else:
        from rig.experiment.runner import run_experiment

        result = run_experiment(twin_cfg, controller=meta.get("controller"), backend="sim", out=out,
                                seed=seed, duration=float(stop["t"]), progress=progress)
    indices = {key: (float(metrics.get(key, np.nan)), float(result.metrics.get(key, np.nan)))
               for key, _ in OURS}
    twin = TwinResult(folder, result.folder, result.stop.ok, result.stop.line(), indices)
    _write(twin, identified, "nominal model" if as_nominal else "plant")
    return twin


def _write(twin: TwinResult, identified: str | Path, role: str) -> None:
    doc = {"recorded": str(twin.recorded), "identified": str(identified), "identified_as": role,
           "twin_completed": twin.ok,
           "indices": {key: {"recorded": a, "twin": b, "difference": d, "relative": r}
                       for key, a, b, d, r in twin.rows()}}
    (twin.twin / TWIN_FILE).write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")


def format_rows(twin: TwinResult) -> str:
    units = dict(OURS)
    lines = [f"{'':<22} {'recorded':>10} {'twin':>10} {'difference':>11} {'relative':>9}"]
    for key, a, b, d, r in twin.rows():
        name = f"{key} [{units[key]}]"
        lines.append(f"{name:<22} {a:>10.4f} {b:>10.4f} {d:>+11.4f} {100 * r:>+8.2f}%")
    return "\n".join(lines)


def _columns(folder: Path, n: int) -> dict[str, np.ndarray]:
    try:
        data = read_record(folder / "samples.bin").as_dict()
    except RecordError as exc:
        raise IdentifyError(str(exc)) from None
    names = [f"{c}{i}" for c in ("q", "qd", "tau") for i in range(1, n + 1)]
    return {"t": data["t"], **{name: data[name] for name in names}}


def plot(twin: TwinResult) -> Path:
    """The recorded and the twin's joint angles and torques overlaid, per joint."""
    from rig.experiment.plots import _pyplot

    plt = _pyplot()
    cfg = _recorded(twin.recorded)[0]
    n = cfg.n_joints
    a, b = _columns(twin.recorded, n), _columns(twin.twin, n)
    fig, axes = plt.subplots(2, n, figsize=(5 * n, 6), sharex=True, squeeze=False)
    for i, joint in enumerate(cfg.joints, start=1):
        top, bottom = axes[0, i - 1], axes[1, i - 1]
        top.plot(a["t"], np.degrees(a[f"q{i}"]), label="recorded", lw=1.0)
        top.plot(b["t"], np.degrees(b[f"q{i}"]), label="twin", lw=1.0, ls="--")
        top.plot(a["t"], np.degrees(a[f"qd{i}"]), label="reference", lw=0.6, color="grey")
        top.set_title(joint.name)
        top.set_ylabel("q [deg]")
        bottom.plot(a["t"], a[f"tau{i}"], label="recorded", lw=0.8)
        bottom.plot(b["t"], b[f"tau{i}"], label="twin", lw=0.8, ls="--")
        bottom.set_ylabel("commanded torque [N·m]")
        bottom.set_xlabel("t [s]")
        top.legend(fontsize=8)
    fig.suptitle(f"{twin.recorded.name} and its twin {twin.twin.name}")
    fig.tight_layout()
    path = twin.twin / PLOT_FILE
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
