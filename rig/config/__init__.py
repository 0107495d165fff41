"""Typed, validated rig configuration (YAML in, immutable objects out)."""

from .loader import DEFAULT_CONFIG, ConfigError, config_from_dict, load_config
from .root import RigConfig

__all__ = ["DEFAULT_CONFIG", "ConfigError", "RigConfig", "config_from_dict", "load_config"]
