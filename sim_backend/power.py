"""Where the simulated rig powers up (cfg.plant.power_up), and what its incremental encoders count from.

A real drive's quadrature counter starts at 0 wherever the arm is when the drive powers up; the host's
encoder.zero_offset_deg means nothing until rig home measures it. The simulated drives do the same when
plant.power_up names a pose: count 0 at that pose's angles. plant.power_up null keeps the simulator's
factory state: the arm at the trajectory's start and each count 0 at the config's own zero offset, as if
homed already (the paper's experiment, bit for bit as before).
"""

from __future__ import annotations

import numpy as np

from rig.config import RigConfig
from rig.model.constraint import ConstraintError, LineConstraint
from rig.model.rule_pose import pose_at

from .errors import SimError


def power_up_pose(cfg: RigConfig) -> np.ndarray | None:
    """q (3,) rad where the arm powers up, or None for the factory state (plant.power_up null)."""
    where = cfg.plant.power_up
    if where is None:
        return None
    try:
        return pose_at(cfg, where, LineConstraint.from_config(cfg))
    except ConstraintError as exc:
        raise SimError(f"plant.power_up: {where}: {exc}") from None


def first_boot(cfg: RigConfig) -> int:
    """HEARTBEAT.boot at the first power-up: 1 for drives that count from where they powered up
    (plant.power_up), 0 for the factory state, whose counts are absolute (no homing needed)."""
    return 0 if cfg.plant.power_up is None else 1


def next_boot(boot: int) -> int:
    """HEARTBEAT.boot after one more power-up: 8 bits, 0 skipped (0 says the counts are absolute)."""
    return boot % 255 + 1
