"""Read a YAML file into a validated RigConfig; every problem is reported with its key path."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import ValidationError

from rig.errors import RigError
from rig.yamlfile import format_validation_error, read_yaml

from .root import RigConfig

DEFAULT_CONFIG = Path(__file__).resolve().parents[2] / "configs" / "uarm.yaml"


class ConfigError(RigError):
    """A config that cannot be used; the message names the file, the key path, the value, the expectation."""


def config_from_dict(data: Any, source: str = "<config>") -> RigConfig:
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: expected a mapping at the top level, got {type(data).__name__}")
    try:
        cfg = RigConfig.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(source, exc)) from None
    from rig.model.task import validate_task  # here, so that importing rig.config stays light

    try:
        validate_task(cfg)
    except ConfigError as exc:
        raise ConfigError(f"{source}: invalid task: {exc}") from None
    return cfg


def load_config(path: str | Path | None = None) -> RigConfig:
    """Load and validate a rig config; the default is configs/uarm.yaml."""
    p = Path(path) if path is not None else DEFAULT_CONFIG
    return config_from_dict(read_yaml(p, "config", ConfigError), str(p))
