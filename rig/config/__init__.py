"""Typed, validated rig configuration (YAML in, immutable objects out): the schema alone.

Load a config through rig.loading (load_config, config_from_dict): it resolves `base:` chains and adds the
checks that need the model (the task, the estimator, the calibration file), which this package must not
import.
"""

from .parse import DEFAULT_CONFIG, ConfigError, parse_config
from .root import RigConfig

__all__ = ["DEFAULT_CONFIG", "ConfigError", "RigConfig", "parse_config"]
