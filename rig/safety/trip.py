"""A tripped check: what, how much, against what limit, when. It maps one to one onto the run's StopReason."""

from __future__ import annotations

from dataclasses import dataclass

from rig.errors import RigError
from rig.runlog import StopReason

# Every check the supervisor runs, by the name a trip reports, in the order they are evaluated (the first
# that fails in a cycle is the one reported).
CHECKS: dict[str, str] = {
    "operator_estop": "the operator asked for an emergency stop (SIGUSR1, or 'e' + Enter on a tty)",
    "estop_frame": "a node asserted its ESTOP input frame",
    "node_fault": "a FAULT frame, or a drive's status bits report fault or a tripped watchdog",
    "heartbeat_lost": "a node's last heartbeat is older than safety.heartbeat_timeout_s",
    "frames_missing": "a state frame missing (or only stale) for safety.missing_cycles consecutive cycles",
    "loop_stalled": "the time since the last cycle above the estimator's max_gap (the host stopped or "
    "starved); the cycle checks it before the estimator takes the sample, so before any check here",
    "loop_overrun": "safety.overrun_cycles consecutive cycles, or M of the last N (safety.overrun_window), "
    "began late (wall clock)",
    "state_not_finite": "q, q-dot or the wrench not finite (NaN, inf) for safety.state_not_finite_cycles "
    "consecutive cycles: every check after it would be blind",
    "joint_position": "a joint outside joints[i].position_limits_deg",
    "joint_velocity": "|dq| of a joint above joints[i].velocity_limit",
    "sensor_saturated": "a DAQ channel at its INA/ADC limit",
    "sensor_frozen": "a DAQ channel reading one code for safety.frozen_cycles fresh cycles (stuck)",
    "force_limit": "|wrench| on an axis above safety.force_fraction of the sensor range (or force_limits)",
    "constraint_force": "|lambda| = |[Fx, Mz]| above safety.constraint_force_limits",
    "tracking_error": "|q - qd| of a joint above safety.tracking_error_limit_deg",
    "torque_command": "a torque command that is not finite (never sent)",
}


@dataclass(frozen=True, slots=True)
class Trip:
    check: str  # a key of CHECKS
    reason: str  # one sentence naming what tripped (joint, node, axis)
    value: float | None  # SI, or a count; None when there is no magnitude (a fault frame)
    limit: float | None
    cycle: int
    t: float

    def stop_reason(self) -> StopReason:
        return StopReason(False, self.reason, cycle=self.cycle, t=self.t, check=self.check,
                          value=self.value, limit=self.limit)

    def line(self) -> str:
        return self.stop_reason().line()


class SafetyTrip(RigError):
    """Raised to unwind the loop through the safe state; carries the trip for the run's stop.json."""

    def __init__(self, trip: Trip) -> None:
        super().__init__(trip.line())
        self.trip = trip
