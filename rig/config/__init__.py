"""Typed, validated rig configuration (YAML in, immutable objects out): the schema alone.

Load a config through rig.loading (load_config, config_from_dict): it adds the checks that need the
model (the task, the estimator, the calibration file), which this package must not import.
"""

from .parse import DEFAULT_CONFIG, ConfigError, parse_config, read_config
from .root import RigConfig

__all__ = ["DEFAULT_CONFIG", "ConfigError", "RigConfig", "parse_config", "read_config"]

_MOVED = {"load_config", "config_from_dict"}


def __getattr__(name: str) -> object:
    if name in _MOVED:  # a clear pointer for code written before the loading step moved out
        raise AttributeError(f"rig.config.{name} is now rig.loading.{name} (schema plus model checks)")
    raise AttributeError(f"module 'rig.config' has no attribute {name!r}")
