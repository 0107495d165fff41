"""Loading a rig config: the schema (rig.config), then every check that needs the model, in one step.

rig.config knows types, ranges and cross-section consistency; whether the task can run on this arm
(rig.model.task), whether the estimator can be built at this rate (rig.estimation) and whether the
calibration file is usable (rig.devices.calibration) needs code that itself imports rig.config. This
module sits above both, so the config stays a pure schema and no package imports its own importer.
Every command loads its config here, a config file with its chain of `base:` files (rig.compose); each
failure is one ConfigError naming the file and the key path (the file the wrong value came from).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rig.compose import Composed, compose
from rig.config import DEFAULT_CONFIG, ConfigError, RigConfig, parse_config
from rig.config.faults import parse_fault_arg
from rig.errors import RigError


def check_model(cfg: RigConfig, source: str, composed: Composed | None = None) -> None:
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
            named = composed.file_of(("sensor", "calibration")) if composed is not None else None
            raise ConfigError(f"{named or source}: sensor.calibration: {exc}") from None


def config_from_dict(data: Any, source: str = "<config>") -> RigConfig:
    """A parsed document -> a RigConfig that passed the schema and the model checks."""
    cfg = parse_config(data, source)
    check_model(cfg, source)
    return cfg


def read_composed(path: str | Path | None = None) -> Composed:
    """A config file and its chain of bases merged into one mapping (default configs/uarm.yaml)."""
    return compose(Path(path) if path is not None else DEFAULT_CONFIG, "config", ConfigError)


def load_config(path: str | Path | None = None, faults: list[str] | tuple[str, ...] = ()) -> RigConfig:
    """Load and check a rig config (default configs/uarm.yaml) on its bases, `--fault` entries appended."""
    composed = read_composed(path)
    data, source = composed.data, composed.source
    if faults:
        data = {**data, "faults": [*(data.get("faults") or []), *_fault_entries(faults)]}
        source += " with --fault"

    def origin(key: list[str]) -> str | None:
        if len(composed.files) == 1 or (faults and key[:1] == ["faults"]):
            return None  # one file: the first line names it already
        file = composed.file_of(key)
        return str(file) if file is not None else "(a default)"

    cfg = parse_config(data, source, origin)
    check_model(cfg, source, composed)
    return cfg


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
