"""Read a YAML file into a validated RigConfig; every problem is reported with its key path."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from rig.errors import RigError

from .root import RigConfig

DEFAULT_CONFIG = Path(__file__).resolve().parents[2] / "configs" / "uarm.yaml"


class ConfigError(RigError):
    """A config that cannot be used; the message names the file, the key path, the value, the expectation."""


def _key_path(loc: tuple[Any, ...]) -> str:
    return ".".join(str(p) for p in loc) or "(top level)"


def format_validation_error(source: str, exc: ValidationError) -> str:
    lines = [f"{source}: invalid config ({exc.error_count()} problem{'s' if exc.error_count() > 1 else ''})"]
    for err in exc.errors():
        loc = _key_path(tuple(p for p in err["loc"] if not str(p).startswith("function-after")))
        if err["type"] == "extra_forbidden":
            lines.append(f"  {loc}: unknown key")
            continue
        value = err.get("input")
        shown = repr(value) if not isinstance(value, dict) else "{...}"
        msg = err["msg"].removeprefix("Value error, ")
        lines.append(f"  {loc}: {msg} (got {shown})")
    return "\n".join(lines)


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
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"cannot read config {p}: {exc.strerror}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p}: not valid YAML: {exc}") from None
    return config_from_dict(data, str(p))
