"""The names the command line offers before anything is loaded: the controllers and the fault kinds.

Plain tuples, so `rig --help` and argument checking import neither pydantic nor the config; the config's
schema takes its Literal types from here (one list of each).
"""

from __future__ import annotations

CONTROLLERS: tuple[str, ...] = ("nom", "nn1", "nn2", "fs1", "fs2")

FAULT_KINDS: tuple[str, ...] = (
    "drop", "delay", "duplicate", "reorder", "corrupt", "silent", "encoder_jump", "sensor_stuck",
    "sensor_saturated", "drive_fault", "bus_off", "estop",
)

# What a run writes beside its record (samples.bin, always): rig.config.run and `rig run --outputs`.
OUTPUTS: tuple[str, ...] = ("csv", "mat", "trace", "figures")
DEFAULT_OUTPUTS: tuple[str, ...] = ("csv", "mat", "trace")  # as every run wrote before the choice
