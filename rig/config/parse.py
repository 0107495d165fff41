"""A parsed config document into a RigConfig checked against the schema; every problem names its key path.

This is the schema alone (types, ranges, cross-section consistency): the checks that need the arm's model
(the task, the estimator) run one step up, in rig.loading, which every command loads its config through.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from rig.errors import RigError
from rig.yamlfile import format_validation_error

from .base import as_tuples
from .root import RigConfig

DEFAULT_CONFIG = Path(__file__).resolve().parents[2] / "configs" / "uarm.yaml"


class ConfigError(RigError):
    """A config that cannot be used; the message names the file, the key path, the value, the expectation."""


def parse_config(data: Any, source: str = "<config>",
                 origin: Callable[[list[str]], str | None] | None = None) -> RigConfig:
    """The schema's RigConfig of a parsed document (no model checks: see rig.loading.config_from_dict);
    `origin` names the file each key path came from (a config on a base), for the messages."""
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: expected a mapping at the top level, got {type(data).__name__}")
    try:
        return RigConfig.model_validate(as_tuples(data))
    except ValidationError as exc:
        raise ConfigError(format_validation_error(source, exc, origin=origin)) from None
