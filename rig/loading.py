"""Loading a rig config: the schema (rig.config), then every check that needs the model, in one step.

rig.config knows types, ranges and cross-section consistency; whether the task can run on this arm
(rig.model.task), whether the estimator can be built at this rate (rig.estimation) and whether the
calibration file is usable (rig.devices.calibration) needs code that itself imports rig.config. This
module sits above both, so the config stays a pure schema and no package imports its own importer.
Every command loads its config here; each failure is one ConfigError naming the file and the key path.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rig.config import DEFAULT_CONFIG, ConfigError, RigConfig, parse_config
from rig.config.faults import parse_fault_arg
from rig.errors import RigError
from rig.yamlfile import read_yaml


def check_model(cfg: RigConfig, source: str) -> None:
    """The checks above the schema; ConfigError `source: ...` naming the key path."""
    from rig.devices.calibration import load_calibration
    from rig.estimation import make_estimator
    from rig.model.task import validate_task

    try:
        validate_task(cfg)
    except ConfigError as exc:
        raise ConfigError(f"{source}: invalid task: {exc}") from None
    try:
        make_estimator(cfg)
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None
    if cfg.sensor.calibration is not None:
        try:
            load_calibration(cfg.sensor.calibration)
        except RigError as exc:
            raise ConfigError(f"{source}: sensor.calibration: {exc}") from None


def config_from_dict(data: Any, source: str = "<config>") -> RigConfig:
    """A parsed document -> a RigConfig that passed the schema and the model checks."""
    cfg = parse_config(data, source)
    check_model(cfg, source)
    return cfg


def load_config(path: str | Path | None = None, faults: list[str] | tuple[str, ...] = ()) -> RigConfig:
    """Load and check a rig config (default configs/uarm.yaml), with `--fault` entries appended."""
    p = Path(path) if path is not None else DEFAULT_CONFIG
    data = read_yaml(p, "config", ConfigError)
    if faults:
        if not isinstance(data, dict):
            raise ConfigError(f"{p}: expected a mapping at the top level, got {type(data).__name__}")
        data = {**data, "faults": [*(data.get("faults") or []), *_fault_entries(faults)]}
    return config_from_dict(data, str(p) if not faults else f"{p} with --fault")


def with_faults(cfg: RigConfig, args: list[str] | tuple[str, ...], source: str = "--fault") -> RigConfig:
    """The config with `--fault KIND[:ARGS]` entries appended to its faults, checked like the YAML."""
    if not args:
        return cfg
    data = cfg.model_dump(mode="python")
    data["faults"] = [*data.get("faults", ()), *_fault_entries(args)]
    return config_from_dict(data, source)


def _fault_entries(args: list[str] | tuple[str, ...]) -> list[dict[str, Any]]:
    try:
        return [parse_fault_arg(a) for a in args]
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
