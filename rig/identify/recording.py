"""A run folder as identification data: q as measured, τ as commanded, the config it ran, its excitation.

A recording that cannot identify anything is refused with the reason (IdentifyError, one line naming the
run and, where it applies, the joint and the time): a run on the rule (its constraint force is not in the
model), a run that stopped early, too short a record, a joint that never moved, a commanded torque at its
limit (clamped: what the drive applied is not what the record's model would predict).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rig.config import ConfigError, RigConfig
from rig.errors import RigError
from rig.loading import config_from_dict
from rig.runlog.record import RecordError, read_record
from rig.yamlfile import read_yaml

from .excitation import Excitation, ExcitationError

EXCITATION_FILE = "excitation.yaml"
MIN_SECONDS = 2.0  # of controlled motion: a few of the slowest dynamics' time constants, and ≥ 1 period
MOVE_COUNTS = 100  # a joint whose range is under this many encoder counts never moved
SATURATION = 1e-9  # N·m: a command this close to a limit was clamped there


class IdentifyError(RigError):
    """A recording or an option that identification refuses; the message names the run and the reason."""


@dataclass(frozen=True)
class Recording:
    folder: Path
    cfg: RigConfig
    t: np.ndarray  # (N,) s, the controlled cycles only
    q: np.ndarray  # (N, n) rad, as the encoders read it
    tau: np.ndarray  # (N, n) N·m, as commanded (after the supervisor's clamp)
    q_true: np.ndarray | None  # (N, n) rad, simulation only
    excitation: Excitation | None
    trajectory_start: float | None  # s after the first controlled cycle where period 1 begins
    periods: int | None
    metrics: dict[str, Any]

    @property
    def dt(self) -> float:
        return self.cfg.timing.period

    @property
    def name(self) -> str:
        return self.folder.name


def load(folder: str | Path) -> Recording:
    folder = Path(folder)
    where = str(folder)
    if not folder.is_dir():
        raise IdentifyError(f"{where}: not a run folder")
    meta = read_yaml(folder / "meta.yaml", "run", IdentifyError)
    try:
        cfg = config_from_dict(meta["config"], f"{where}/meta.yaml config")
    except (KeyError, TypeError):
        raise IdentifyError(f"{where}/meta.yaml: no config section") from None
    except ConfigError as exc:
        raise IdentifyError(str(exc)) from None
    if cfg.task.constraint is not None:
        raise IdentifyError(f"{where}: a run on the rule (task.constraint set): the constraint force acts on "
                            "the arm and the model here has none; identify from free-space runs (rig excite)")
    try:
        stop = json.loads((folder / "stop.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise IdentifyError(f"{where}: no readable stop.json ({exc})") from None
    if not stop.get("ok"):
        raise IdentifyError(f"{where}: the run stopped early ({stop.get('message') or stop.get('reason')}); "
                            "a stopped run is not used")
    try:
        data = read_record(folder / "samples.bin").as_dict()
    except RecordError as exc:
        raise IdentifyError(str(exc)) from None
    n = cfg.n_joints
    stack = lambda p: np.column_stack([data[f"{p}{i}"] for i in range(1, n + 1)])  # noqa: E731
    q, tau, qd = stack("q"), stack("tau"), stack("qd")
    ran = np.isfinite(q).all(axis=1) & np.isfinite(qd).all(axis=1)
    if "phase" in data:  # an approach to the start comes first (phase 1, 2): the record is what follows
        ran &= data["phase"] == 0
    first = int(np.argmax(ran)) if ran.any() else len(ran)
    keep = slice(first, len(ran))
    q_true = stack("q_true")[keep] if "q_true1" in data and np.isfinite(data["q_true1"]).all() else None
    excitation = start = periods = None
    if (folder / EXCITATION_FILE).exists():
        raw = read_yaml(folder / EXCITATION_FILE, "excitation", IdentifyError)
        try:
            excitation = Excitation.from_dict(raw["excitation"], f"{where}/{EXCITATION_FILE}")
            start, periods = float(raw["trajectory_start"]), int(raw["periods"])
        except (ExcitationError, KeyError, TypeError, ValueError) as exc:
            raise IdentifyError(f"{where}/{EXCITATION_FILE}: {exc}") from None
    try:
        metrics = json.loads((folder / "metrics.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        metrics = {}
    rec = Recording(folder, cfg, data["t"][keep], q[keep], tau[keep], q_true, excitation, start, periods,
                    metrics)
    check(rec)
    return rec


def check(rec: Recording) -> None:
    """Refuse what cannot be identified from: too short, a joint at rest, a clamped command."""
    where = str(rec.folder)
    if rec.t.size < 2 or rec.t[-1] - rec.t[0] < MIN_SECONDS:
        span = float(rec.t[-1] - rec.t[0]) if rec.t.size >= 2 else 0.0
        raise IdentifyError(f"{where}: too short: {span:.3f} s of controlled motion, "
                            f"at least {MIN_SECONDS:g} s")
    if not (np.isfinite(rec.q).all() and np.isfinite(rec.tau).all()):
        bad = int(np.argmax(~(np.isfinite(rec.q).all(axis=1) & np.isfinite(rec.tau).all(axis=1))))
        raise IdentifyError(f"{where}: q or tau is not finite at t = {rec.t[bad]:.3f} s")
    for i, joint in enumerate(rec.cfg.joints):
        resolution = 2.0 * np.pi / joint.encoder.counts_per_joint_rev
        span = float(np.ptp(rec.q[:, i]))
        if span < MOVE_COUNTS * resolution:
            raise IdentifyError(f"{where}: {joint.name} never moved (range {span:.2e} rad, under "
                                f"{MOVE_COUNTS} encoder counts): its parameters cannot be identified")
        limit = min(rec.cfg.safety.torque_limits[i], joint.motor.torque_limit)
        hit = np.abs(rec.tau[:, i]) >= limit - SATURATION
        if hit.any():
            k = int(np.argmax(hit))
            raise IdentifyError(f"{where}: {joint.name}'s command is saturated at {limit:g} N·m from "
                                f"t = {rec.t[k]:.3f} s ({int(hit.sum())} cycles): the applied torque is not "
                                "known there; excite within the limits")
    if rec.excitation is not None and rec.excitation.q0.size != rec.cfg.n_joints:
        raise IdentifyError(f"{where}/{EXCITATION_FILE}: {rec.excitation.q0.size} joints, the rig has "
                            f"{rec.cfg.n_joints}")


def as_error(exc: Exception) -> IdentifyError:
    return exc if isinstance(exc, IdentifyError) else IdentifyError(str(exc))
