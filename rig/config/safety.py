"""The safety supervisor's limits: every check has one, and none is left to a silent default.

Joint position and velocity limits live with each joint (joints[i].position_limits_deg, .velocity_limit);
this section holds the rest. Limits that depend on other sections (a drive's torque limit, the sensor's
axis ranges, the heartbeat period) are checked by `check_safety`, called from RigConfig's validator, so a
config that could not be enforced is rejected before anything moves, naming the key path.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Annotated

from pydantic import Field

from rig.sensor.equations import WRENCH_AXES, axis_ranges

from .base import Section

Limit = Annotated[float, Field(gt=0)]
HEARTBEAT_COUNTER_WRAP = 256  # HEARTBEAT.counter is 8 bits

if TYPE_CHECKING:
    from .root import RigConfig


class SafetyConfig(Section):
    torque_limits: tuple[Limit, ...] = Field(
        description="N·m per joint: commands are clamped here (at most the drive's own torque_limit)"
    )
    force_fraction: float = Field(
        gt=0, le=1, description="each wrench axis trips at this fraction of the sensor's range (Table 1)"
    )
    force_limits: tuple[Limit, Limit, Limit, Limit, Limit, Limit] | None = Field(
        None, description="N, N·m per axis [Fx, Fy, Fz, Mx, My, Mz]; overrides force_fraction when given"
    )
    constraint_force_limits: tuple[Limit, Limit] = Field(
        description="|lambda| = |[Fx, Mz]| beyond which the run stops, N and N·m"
    )
    tracking_error_limit_deg: float = Field(gt=0, le=180.0, description="|q - qd| of any joint, degrees")
    missing_cycles: int = Field(
        ge=1, description="a state frame missing or stale in this many consecutive cycles trips"
    )
    state_not_finite_cycles: int = Field(
        ge=1, description="q, q-dot or the wrench not finite this many consecutive cycles trips "
        "(state_not_finite); at least missing_cycles, so a missing frame is named as such first"
    )
    heartbeat_timeout_s: float = Field(gt=0, description="s since a node's last heartbeat before it trips")
    overrun_cycles: int = Field(ge=1, description="this many consecutive late cycles trip (wall clock)")
    overrun_window: tuple[int, int] = Field(
        description="[M, N]: M late cycles among the last N trip (wall clock), which catches a loop late "
        "every other cycle that never makes overrun_cycles in a row"
    )
    frozen_cycles: int | None = Field(
        ge=2, description="a DAQ channel reading the very same code this many fresh cycles in a row is "
        "stuck (its noise stopped); null turns the check off (a noise-free simulated sensor)"
    )

    @property
    def tracking_error_limit(self) -> float:
        """rad."""
        return math.radians(self.tracking_error_limit_deg)


def check_safety(cfg: RigConfig) -> None:
    """Cross-section consistency of the safety limits; raises ValueError naming the key path."""
    s = cfg.safety
    n = len(cfg.joints)
    if len(s.torque_limits) != n:
        raise ValueError(
            f"safety.torque_limits has {len(s.torque_limits)} entries, expected one per joint ({n})"
        )
    for i, (limit, joint) in enumerate(zip(s.torque_limits, cfg.joints, strict=True)):
        drive = joint.motor.torque_limit
        if limit > drive:
            raise ValueError(
                f"safety.torque_limits.{i}: {limit} N·m is above {joint.name}'s drive limit "
                f"joints.{i}.motor.torque_limit = {drive} N·m"
            )
    ranges = axis_ranges(cfg.sensor.d1, cfg.sensor.d2, cfg.sensor.cell_range)
    if s.force_limits is not None:
        for i, (limit, top) in enumerate(zip(s.force_limits, ranges, strict=True)):
            if limit > top:
                raise ValueError(
                    f"safety.force_limits.{i} ({WRENCH_AXES[i]}): {limit} is above the sensor's range "
                    f"{top:.4g} (sensor.cell_range, d1, d2)"
                )
    forces = force_limits(cfg)
    for i, axis in enumerate((0, 5)):
        limit = s.constraint_force_limits[i]
        if limit >= forces[axis]:  # force_limit is checked first: at or above it this never trips
            raise ValueError(
                f"safety.constraint_force_limits.{i} ({WRENCH_AXES[axis]}): {limit} is not below the "
                f"{WRENCH_AXES[axis]} force limit {forces[axis]:.4g}, so it could never trip"
            )
    # A run of cycles the host may stay blind (no frame, a non-finite state, late cycles) must end before
    # a drive's watchdog would act on its own: the host trips first and says why.
    for key, cycles in (("missing_cycles", s.missing_cycles),
                        ("state_not_finite_cycles", s.state_not_finite_cycles),
                        ("overrun_cycles", s.overrun_cycles)):
        blind = cycles / cfg.timing.rate_hz
        for i, joint in enumerate(cfg.joints):
            if blind >= joint.motor.watchdog_s:
                raise ValueError(
                    f"safety.{key}: {cycles} cycles ({blind * 1e3:.4g} ms) is not shorter "
                    f"than joints.{i}.motor.watchdog_s ({joint.motor.watchdog_s * 1e3:.4g} ms): the drive "
                    "would brake on its own before the host noticed and said why"
                )
    if s.state_not_finite_cycles < s.missing_cycles:
        raise ValueError(
            f"safety.state_not_finite_cycles: {s.state_not_finite_cycles} is below safety.missing_cycles = "
            f"{s.missing_cycles}: a frame that has not come yet would be reported as a non-finite state"
        )
    rate = cfg.timing.rate_hz
    if s.overrun_window[1] > rate:
        raise ValueError(f"safety.overrun_window.1: {s.overrun_window[1]} cycles is longer than one second "
                         f"at timing.rate_hz = {rate:g}")
    if s.frozen_cycles is not None and s.frozen_cycles > rate:
        raise ValueError(f"safety.frozen_cycles: {s.frozen_cycles} cycles is longer than one second at "
                         f"timing.rate_hz = {rate:g}: a stuck channel would go unnoticed that long")
    m, n_window = s.overrun_window
    for i, v in enumerate(s.overrun_window):
        if v < 1:
            raise ValueError(f"safety.overrun_window.{i}: must be >= 1, got {v}")
    if m > n_window:
        raise ValueError(
            f"safety.overrun_window: M = {m} late cycles cannot fit in the last N = {n_window} cycles, so it "
            "could never trip; expected [M, N] with M <= N"
        )
    if s.heartbeat_timeout_s <= cfg.timing.heartbeat_period_s:
        raise ValueError(
            f"safety.heartbeat_timeout_s: {s.heartbeat_timeout_s} s must exceed "
            f"timing.heartbeat_period_s = {cfg.timing.heartbeat_period_s} s, or every healthy node trips"
        )
    longest = HEARTBEAT_COUNTER_WRAP * cfg.timing.heartbeat_period_s
    if s.heartbeat_timeout_s >= longest:
        raise ValueError(
            f"safety.heartbeat_timeout_s: {s.heartbeat_timeout_s} s is not shorter than "
            f"{HEARTBEAT_COUNTER_WRAP} heartbeat periods ({longest:g} s), the heartbeat counter's wrap"
        )
    for i, (ref, limit) in enumerate(zip(cfg.task.force_reference, s.constraint_force_limits, strict=True)):
        if abs(ref) >= limit:
            raise ValueError(
                f"task.force_reference.{i}: {ref} is not inside safety.constraint_force_limits.{i} = "
                f"{limit}: the run would trip by design"
            )


def force_limits(cfg: RigConfig) -> tuple[float, ...]:
    """The per-axis wrench limits in force: explicit force_limits, else force_fraction of the ranges."""
    s = cfg.safety
    if s.force_limits is not None:
        return tuple(float(v) for v in s.force_limits)
    ranges = axis_ranges(cfg.sensor.d1, cfg.sensor.d2, cfg.sensor.cell_range)
    return tuple(float(s.force_fraction * r) for r in ranges)
