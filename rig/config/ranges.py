"""Ranges that depend on two sections: a value that is finite and typed can still be out of physical reach.

Called from RigConfig's validator after the per-joint lengths are known to agree; each message names the
key path and the key it was compared with.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from .arm import COUNT_HALF_RANGE

if TYPE_CHECKING:
    from .root import RigConfig


def check_ranges(cfg: RigConfig) -> None:
    rate = cfg.timing.rate_hz
    nyquist = rate / 2.0
    dist = cfg.task.disturbance
    for i, joint in enumerate(cfg.joints):
        drive = joint.motor.torque_limit
        # One period's motion at the velocity limit must stay well inside the wire count's half range, or
        # the host could not unwrap the count (and the velocity check would read a wrapped, slower joint).
        counts = joint.velocity_limit / rate * joint.encoder.counts_per_joint_rev / (2 * math.pi)
        if counts >= COUNT_HALF_RANGE / 4:
            raise ValueError(
                f"joints.{i}.velocity_limit: {joint.velocity_limit} rad/s moves {counts:.4g} counts a period,"
                f" beyond what ENC_STATE's {COUNT_HALF_RANGE * 2}-count wire can follow at timing.rate_hz"
            )
        if abs(dist.amplitudes[i]) > drive:
            raise ValueError(
                f"task.disturbance.amplitudes.{i}: {dist.amplitudes[i]} N·m is beyond joints.{i}.motor."
                f"torque_limit = {drive} N·m (a disturbance no drive of this arm could meet)"
            )
        if dist.frequencies_hz[i] >= nyquist:
            raise ValueError(
                f"task.disturbance.frequencies_hz.{i}: {dist.frequencies_hz[i]} Hz is not below the control "
                f"rate's Nyquist frequency {nyquist:g} Hz (timing.rate_hz / 2)"
            )
        if cfg.plant.coulomb_friction[i] > drive:
            raise ValueError(
                f"plant.coulomb_friction.{i}: {cfg.plant.coulomb_friction[i]} N·m is beyond joints.{i}.motor."
                f"torque_limit = {drive} N·m: the joint could never move"
            )
    preload = cfg.plant.sensor.preload
    if preload > cfg.sensor.cell_range:
        raise ValueError(
            f"plant.sensor.preload: {preload} N is beyond sensor.cell_range = {cfg.sensor.cell_range} N"
        )
