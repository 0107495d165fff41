"""Homing: where the incremental encoders' zero comes from (rig home), in the zero file the config names."""

from .zerofile import ZeroFile, ZeroFileError, check_boots, homed_config, load_zero, write_zero

__all__ = ["ZeroFile", "ZeroFileError", "check_boots", "homed_config", "load_zero", "write_zero"]
