"""The zero file: each joint's encoder zero offset as rig home measured it, and the drives' boot count then.

A quadrature count means an angle only within the power-up it was counted in: the file records each
node's HEARTBEAT.boot at homing, and a run refuses it once a drive reports another one (it lost its count).
YAML, written atomically; its path and sha256 go into every run's meta.yaml (as the calibration file's).
"""

from __future__ import annotations

import datetime as _dt
import math
from dataclasses import dataclass
from pathlib import Path

import yaml

from rig.config import RigConfig
from rig.errors import RigError
from rig.yamlfile import read_yaml, write_atomically

FORMAT = 1


class ZeroFileError(RigError):
    """A zero file that is missing, unreadable, for another rig, or from another power-up."""


@dataclass(frozen=True)
class ZeroFile:
    offsets_deg: dict[str, float]  # joint name -> encoder.zero_offset_deg
    boots: dict[str, int]  # node name -> HEARTBEAT.boot at homing
    pose_deg: tuple[float, ...]  # the pose homed at
    at: str  # how it was named: "start", or "deg Q1,Q2,Q3"


def write_zero(path: str | Path, zero: ZeroFile) -> None:
    data = {"format": FORMAT, "written": _dt.datetime.now().astimezone().isoformat(timespec="seconds"),
            "at": zero.at, "pose_deg": [float(v) for v in zero.pose_deg],
            "joints": {name: {"zero_offset_deg": float(v), "boot": zero.boots.get(name)}
                       for name, v in zero.offsets_deg.items()},
            "boots": dict(zero.boots)}
    p = Path(path)
    try:
        write_atomically(p, yaml.safe_dump(data, sort_keys=False))
    except OSError as exc:
        raise ZeroFileError(f"homing.zero_file {p}: cannot write it: {exc.strerror or exc}") from None


def load_zero(path: str | Path, cfg: RigConfig) -> ZeroFile:
    p = Path(path)
    where = f"homing.zero_file {p}"
    if not p.exists():
        raise ZeroFileError(f"{where}: no such file: home the arm first (rig home --at start)")
    data = read_yaml(p, "zero file", ZeroFileError)  # the project's one reader: regular, bounded, no dup keys
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ZeroFileError(f"{where}: not a zero file of format {FORMAT} (rig home writes one)")
    joints = data.get("joints")
    names = [j.name for j in cfg.joints]
    if not isinstance(joints, dict) or sorted(joints) != sorted(names):
        raise ZeroFileError(f"{where}: joints {sorted(joints or {})} are not this rig's {names}")
    offsets: dict[str, float] = {}
    for name in names:
        value = joints[name].get("zero_offset_deg") if isinstance(joints[name], dict) else None
        if not isinstance(value, int | float) or not math.isfinite(value):
            raise ZeroFileError(f"{where}: joints.{name}.zero_offset_deg: a finite number, got {value!r}")
        offsets[name] = float(value)
    boots = data.get("boots")
    if not isinstance(boots, dict) or not all(isinstance(v, int) for v in boots.values()):
        raise ZeroFileError(f"{where}: boots: node name -> HEARTBEAT.boot, got {boots!r}")
    return ZeroFile(offsets, dict(boots), tuple(data.get("pose_deg") or ()), str(data.get("at", "?")))


def homed_config(cfg: RigConfig) -> RigConfig:
    """cfg with the zero file's offsets in its joints' encoders (cfg as it is when it names none)."""
    if cfg.homing.zero_file is None:
        return cfg
    zero = load_zero(cfg.homing.zero_file, cfg)
    return with_offsets(cfg, zero.offsets_deg)


def with_offsets(cfg: RigConfig, offsets_deg: dict[str, float]) -> RigConfig:
    joints = tuple(j.model_copy(update={"encoder": j.encoder.model_copy(
        update={"zero_offset_deg": offsets_deg[j.name]})}) for j in cfg.joints)
    return cfg.model_copy(update={"joints": joints})


def check_boots(cfg: RigConfig, boots: dict[str, int | None]) -> None:
    """Refuse when a node now reports another power-up than the zero file recorded (its counts were lost),
    or, with no zero file named, when a drive says its counts are incremental (HEARTBEAT.boot 1-255; 0 is
    a drive whose counts are absolute, homed at the factory). `boots`: each node's HEARTBEAT.boot now
    (Rig.boots(), after configure)."""
    if cfg.homing.zero_file is None:
        drives = {j.name for j in cfg.joints}
        counting = [f"{name} (boot {b})" for name, b in boots.items() if name in drives and b]
        todo = "name a zero file in the config and run rig home"
        if counting:
            raise ZeroFileError(f"homing.zero_file: none named, and the drives count from where they powered "
                                f"up ({', '.join(counting)}): {todo}")
        return
    zero = load_zero(cfg.homing.zero_file, cfg)
    changed = [f"{name} boot {now} (homed at boot {zero.boots.get(name)})" for name, now in boots.items()
               if name in zero.boots and now != zero.boots[name]]
    if changed:
        raise ZeroFileError(f"homing.zero_file {cfg.homing.zero_file}: the drives powered up since homing "
                            f"({', '.join(changed)}): their counts start anew; run rig home")


def refuse_unhomed(cfg: RigConfig, backend: str) -> None:
    """Before a run: the zero file the config names must load; a simulated rig that powers up with
    incremental counts (plant.power_up) needs one, as the real rig does."""
    if cfg.homing.zero_file is not None:
        load_zero(cfg.homing.zero_file, cfg)
    elif backend == "sim" and cfg.plant.power_up is not None:
        raise ZeroFileError(f"plant.power_up: {cfg.plant.power_up}: the simulated drives count from zero "
                            "where the arm powered up; name homing.zero_file and run rig home")
