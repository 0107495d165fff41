"""identified.yaml: the identified arm as a config fragment (arm:, plant:), and its record (identification:).

`arm:` is a physically consistent arm reproducing the identified base parameters (rig.identify.physical),
with the recorded config's link lengths and gravity; `plant:` the identified friction and the torque
constants relative to joint 1's (mass and inertia factors 1: with this arm: the simulated plant is the
identified arm). Paste both into a config to use the identified model as the controllers' nominal model
and as the simulator's plant; `plant_of` makes the twin's config instead: the recorded run's nominal model
kept, its simulated plant the identified arm. `identification:` is what the fit found, beside the nominal
values, for people: the loader of configs does not read it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import yaml

from rig.config import RigConfig
from rig.loading import config_from_dict
from rig.yamlfile import read_yaml

from .pipeline import Result, Validation
from .recording import IdentifyError

IDENTIFIED_FILE = "identified.yaml"
SAME_COM = 1e-9  # m: a centre of mass the plant's factors can carry is the nominal one, to rounding


def _floats(x: Any) -> list[float]:
    return [float(v) for v in np.ravel(x)]


def fragment(result: Result) -> dict[str, Any]:
    """The arm: and plant: sections of identified.yaml."""
    arm = result.consistent.arm
    base, n = result.base, result.base.n
    k = base.n_inertial
    pi = result.consistent.parameters
    links = [{"mass": float(m), "inertia": float(i), "length": float(length), "com": float(c)}
             for m, i, length, c in zip(arm.masses, arm.inertias, base.lengths, arm.coms, strict=True)]
    gains = result.gains
    return {
        "arm": {"links": links, "gravity": _floats(base.gravity)},
        "plant": {
            "mass_factors": [1.0] * n,
            "inertia_factors": [1.0] * n,
            "viscous_friction": _floats(pi[k:k + n]),
            "coulomb_friction": _floats(pi[k + n:k + 2 * n]),
            "coulomb_velocity": float(base.coulomb_velocity),
            "torque_constant_error": _floats(gains - 1.0),
        },
    }


def record(result: Result, validation: Validation | None) -> dict[str, Any]:
    """The identification: section: every parameter with its standard deviation beside the nominal one."""
    fit, cons = result.fit, result.consistent
    base = result.base
    units = dict(zip(base.names, base.units, strict=True))
    params: dict[str, Any] = {}
    for i, name in enumerate(fit.names):
        entry = {"identified": float(fit.estimate[i]), "std": float(fit.std[i])}
        if i < base.size:
            entry.update(consistent=float(cons.parameters[i]), nominal=float(result.nominal_parameters[i]),
                         unit=units[name], moved_sigma=float(cons.moved[i]))
        else:
            entry.update(nominal=1.0, unit="1, of joint 1's torque constant")
        params[name] = entry
    beyond = [name for name, m in zip(base.names, cons.moved, strict=True) if abs(m) > 1.0]
    joints = [j.name for j in result.recordings[0].cfg.joints]
    out: dict[str, Any] = {
        "runs": [str(r.folder) for r in result.recordings],
        "identifies": "the model that predicts the commanded torque, in joint 1's torque-constant units "
                      "(docs/identify.md)",
        "condition_number": float(fit.condition),
        "equations": fit.rows,
        "residual_std_Nm": dict(zip(joints, _floats(fit.sigma), strict=True)),
        "periods_averaged": [int(d.averaged) for d in result.data],
        "parameters": params,
        "consistency": {
            "projected": bool(cons.projected),
            "moved_beyond_one_std": beyond,
        },
    }
    if validation is not None:
        out["validation"] = {
            "run": str(validation.folder),
            "rms_error_Nm": dict(zip(joints, _floats(validation.rms_error), strict=True)),
            "rms_torque_Nm": dict(zip(joints, _floats(validation.rms_torque), strict=True)),
            "relative": dict(zip(joints, _floats(validation.relative), strict=True)),
        }
    return out


def write(result: Result, validation: Validation | None, folder: str | Path) -> Path:
    path = Path(folder) / IDENTIFIED_FILE
    doc = {**fragment(result), "identification": record(result, validation)}
    head = ("# rig identify: arm: and plant: are a config fragment (the identified arm, its friction and\n"
            "# torque constants); identification: is the fit's record (docs/identify.md)\n")
    path.write_text(head + yaml.safe_dump(doc, sort_keys=False, allow_unicode=True), encoding="utf-8")
    return path


def read(path: str | Path) -> dict[str, Any]:
    """An identified.yaml's arm: and plant: sections, or an IdentifyError naming the file."""
    path = Path(path)
    if path.is_dir():
        path = path / IDENTIFIED_FILE
    data = read_yaml(path, "identified", IdentifyError)
    if not (isinstance(data, dict) and all(isinstance(data.get(k), dict) for k in ("arm", "plant"))):
        raise IdentifyError(f"{path}: no arm: and plant: sections (written by rig identify?)")
    return {"arm": data["arm"], "plant": data["plant"], "source": str(path)}


def with_model(cfg: RigConfig, identified: dict[str, Any]) -> RigConfig:
    """cfg with the identified arm and plant sections in (nominal model and simulated plant alike)."""
    data = cfg.model_dump(mode="json")
    data["arm"] = {**data["arm"], **identified["arm"]}
    data["plant"] = {**data["plant"], **identified["plant"]}
    return config_from_dict(data, identified["source"])


def nominal_of(cfg: RigConfig, identified: dict[str, Any]) -> RigConfig:
    """cfg with the identified arm as the controllers' nominal model and the same simulated plant: its
    factors rescaled to the new arm (the plant's centres of mass are the nominal ones, so must these be)."""
    twin = plant_of(cfg, identified)  # checks the links; its factors are identified / cfg's
    data = cfg.model_dump(mode="json")
    p = data["plant"]
    p["mass_factors"] = [f / g for f, g in zip(cfg.plant.mass_factors, twin.plant.mass_factors, strict=True)]
    p["inertia_factors"] = [f / g for f, g in zip(cfg.plant.inertia_factors, twin.plant.inertia_factors,
                                                  strict=True)]
    pairs = zip(data["arm"]["links"], identified["arm"]["links"], strict=True)
    data["arm"]["links"] = [{**link, "mass": float(new["mass"]), "inertia": float(new["inertia"])}
                            for link, new in pairs]
    return config_from_dict(data, f"{identified['source']} as the run's nominal model")


def plant_of(cfg: RigConfig, identified: dict[str, Any]) -> RigConfig:
    """cfg's nominal model kept, its simulated plant the identified arm (factors of cfg's links)."""
    source = identified["source"]
    links = identified["arm"].get("links")
    if not isinstance(links, list) or len(links) != len(cfg.arm.links):
        raise IdentifyError(f"{source}: arm.links: {cfg.n_joints} links expected")
    masses, inertias = [], []
    for i, (mine, theirs) in enumerate(zip(cfg.arm.links, links, strict=True), start=1):
        try:
            com, length = float(theirs["com"]), float(theirs["length"])
            masses.append(float(theirs["mass"]) / mine.mass)
            inertias.append(float(theirs["inertia"]) / mine.inertia)
        except (KeyError, TypeError, ValueError):
            raise IdentifyError(f"{source}: arm.links[{i}]: mass, inertia, length and com expected") from None
        if abs(length - mine.length) > SAME_COM:
            raise IdentifyError(f"{source}: arm.links[{i}].length {length:g} m is not the run's "
                                f"{mine.length:g} m: another arm")
        if abs(com - mine.com) > SAME_COM:
            raise IdentifyError(f"{source}: arm.links[{i}].com {com:g} m is not the run's {mine.com:g} m: "
                                "the simulated plant keeps the nominal centres of mass (plant: scales mass "
                                "and inertia only); use the fragment as the config instead")
    data = cfg.model_dump(mode="json")
    plant = {k: v for k, v in identified["plant"].items() if k not in ("mass_factors", "inertia_factors")}
    data["plant"] = {**data["plant"], **plant, "mass_factors": masses, "inertia_factors": inertias}
    return config_from_dict(data, f"{source} as the run's plant")
