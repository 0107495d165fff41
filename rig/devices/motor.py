"""A joint's motor driver as the host sees it: torque -> command slot, and the drive's reported status.

The command is quantised with the catalogue's scale and saturated at the configured torque limit (or the
slot's range, if narrower); every clamp is counted, because a controller that lives at the limit is a
finding, not noise. A non-finite torque is refused outright: it must never reach a drive.
"""

from __future__ import annotations

import math

from rig.config.arm import JointConfig
from rig.errors import RigError

from .node import NodeMonitor


class MotorDriver(NodeMonitor):
    def __init__(
        self, joint: JointConfig, *, newton_metre_per_bit: float, raw_min: int, raw_max: int
    ) -> None:
        super().__init__(joint.name, joint.node_id)
        self.scale = newton_metre_per_bit
        self.raw_min, self.raw_max = raw_min, raw_max
        self.torque_limit = min(joint.motor.torque_limit, raw_max * self.scale, -raw_min * self.scale)
        # The largest code whose torque is within the limit (never round a clamp up past it).
        self.code_limit = math.floor(self.torque_limit / self.scale + 1e-9)
        self.clamps = 0
        # Status bits of the last ENC_STATE; a drive is assumed disabled and braked until it says otherwise.
        self.enabled = False
        self.brake = True
        self.fault = False
        self.watchdog = False

    def command(self, torque: float) -> int:
        """Torque in N·m -> the raw slot value (nearest code), clamped to ±torque_limit."""
        if not math.isfinite(torque):
            raise RigError(f"{self.label}: torque {torque!r} is not finite; nothing was sent")
        raw = round(torque / self.scale)
        if abs(raw) > self.code_limit:
            self.clamps += 1
            raw = self.code_limit if raw > 0 else -self.code_limit
        return raw

    def on_status(self, enabled: bool, brake: bool, fault: bool, watchdog: bool) -> None:
        self.enabled, self.brake, self.fault, self.watchdog = enabled, brake, fault, watchdog
