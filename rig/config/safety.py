"""The safety supervisor's limits: every check has one, and none is left to a silent default.

Joint position and velocity limits live with each joint (joints[i].position_limits_deg, .velocity_limit);
this section holds the rest. Limits that depend on other sections (a drive's torque limit, the sensor's
axis ranges, the heartbeat period) are checked with the whole config (rig.config.root), so a config that
could not be enforced is rejected before anything moves, naming the key path.
"""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import Field

from .base import Section

Limit = Annotated[float, Field(gt=0)]
HEARTBEAT_COUNTER_WRAP = 256  # HEARTBEAT.counter is 8 bits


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
