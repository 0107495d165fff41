"""One joint node's firmware: a motor driver with brake and watchdog, reading its quadrature encoder.

The state machine (the spec a firmware author copies; docs/simulator.md, "The nodes' behaviour"):
  boot -> ready          at power-up and after NMT reset (a heartbeat for each state)
  ready -> operational   NMT enable (the brake stays as it is: brake_off releases it)
  operational -> ready   NMT disable (zero torque)
  any -> fault           the watchdog (or a fault hook): zero torque, brake on, FAULT frame
  fault -> ready         NMT clear_fault or reset (still disabled, brake on)
A TORQUE_CMD slot is applied only in operational with the brake released and the command's counter
equal to the last SYNC's; anything else is counted and ignored. The drive saturates at its torque limit.
The watchdog runs while the drive could move the arm (operational, brake released) and counts SYNC
periods without a valid command: simulated time, so a lockstep run stays deterministic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from firmware_protocol import codec
from firmware_protocol.catalogue import CATALOGUE
from rig.config.arm import JointConfig
from rig.devices.encoder import EncoderScale

NodeState = CATALOGUE.enums["NodeState"]
FaultCode = CATALOGUE.enums["FaultCode"]
NmtCommand = CATALOGUE.enums["NmtCommand"]
# HEARTBEAT.counter wraps at its raw range (8 bits: 256), as the catalogue defines it
_HEARTBEAT_MODULO = CATALOGUE.spec("HEARTBEAT").signal("counter").raw_max + 1
_ENC_STATE = codec.messages.ENC_STATE
_new_message = tuple.__new__  # a message from the tuple of its fields, in order
_OPERATIONAL = NodeState.OPERATIONAL
_COUNT = CATALOGUE.spec("ENC_STATE").signal("count")
_COUNT_MOD = 1 << _COUNT.length
_COUNT_SIGNED = _COUNT.signed


def wire_count(counts: int) -> int:
    """An unbounded decoder count as the catalogue's count field carries it (modulo 2^bits)."""
    raw = counts % _COUNT_MOD
    return raw - _COUNT_MOD if _COUNT_SIGNED and raw >= _COUNT_MOD >> 1 else raw


@dataclass(frozen=True)
class DriveParameters:
    """What a joint node is, from its config and the control period: fixed for the node's life."""

    name: str
    node_id: int
    encoder: EncoderScale
    torque_limit: float  # N·m, the drive saturates there
    watchdog_periods: int  # SYNC periods without a valid command before the watchdog trips

    @classmethod
    def from_config(cls, cfg: JointConfig, period: float) -> DriveParameters:
        # round(), not floor(): 0.02 / 0.001 is 19.999999999999996 in floating point
        periods = max(1, round(cfg.motor.watchdog_s / period))
        encoder = EncoderScale.from_config(cfg.encoder)
        return cls(cfg.name, cfg.node_id, encoder, cfg.motor.torque_limit, periods)

    def c_params(self) -> dict[str, float | int]:
        """The node's constants by the compiled node's names (csrc/joint_node.h), the encoder's included."""
        e = self.encoder
        return {"node_id": self.node_id, "rad_per_count": e.rad_per_count, "sign": e.sign,
                "zero_offset": e.zero_offset, "torque_limit": self.torque_limit,
                "watchdog_periods": self.watchdog_periods}


@dataclass
class JointCounters:
    """What a drive counts; a firmware would expose the same through a diagnostic frame."""

    applied: int = 0  # commands applied
    stale: int = 0  # commands whose counter was not the last SYNC's
    refused: int = 0  # fresh commands while not operational or braked
    clamped: int = 0  # applied commands saturated at the torque limit
    watchdog_trips: int = 0
    nmt_refused: int = 0  # NMT commands not allowed in the current state


class JointNode:
    """Drive + encoder of one joint; the SYNC cycle feeds it and turns its answers into frames."""

    def __init__(self, parameters: DriveParameters) -> None:
        self.parameters = parameters
        p = parameters  # its fields as attributes: read on every command and every SYNC
        self.name, self.node_id, self.encoder = p.name, p.node_id, p.encoder
        self.torque_limit, self.watchdog_periods = p.torque_limit, p.watchdog_periods
        self.counters = JointCounters()
        self.heartbeat_counter = 0
        self._power_up()

    def _power_up(self) -> None:
        self.state = NodeState.BOOT
        self.enabled = False
        self.brake = True
        self.torque = 0.0
        self.watchdog_tripped = False
        self.fault_code = FaultCode.NONE
        self.periods_without_command = 0

    # --- inputs --------------------------------------------------------------------------------
    def boot(self) -> list[int]:
        """Power-up or reset: boot, then ready. Returns the states to announce (one heartbeat each)."""
        self._power_up()
        self.state = NodeState.READY
        return [NodeState.BOOT, NodeState.READY]

    @property
    def drives(self) -> bool:
        """True while the drive applies torque: operational with the brake released."""
        return self.state == NodeState.OPERATIONAL and not self.brake

    def command(self, torque: float, fresh: bool) -> None:
        """A TORQUE_CMD slot for this joint; `fresh` is counter == the last SYNC's counter."""
        if not fresh:
            self.counters.stale += 1
            return
        if self.state != _OPERATIONAL or self.brake:  # not self.drives, written out (every SYNC)
            self.counters.refused += 1
            return
        if not math.isfinite(torque):  # the wire cannot carry one; a fault hook might
            self.counters.refused += 1
            return
        if abs(torque) > self.torque_limit:
            self.counters.clamped += 1
            torque = math.copysign(self.torque_limit, torque)
        self.torque = torque
        self.counters.applied += 1
        self.periods_without_command = 0

    def nmt(self, command: int) -> list[int]:
        """An NMT command for this node; returns the states to announce (empty if unchanged)."""
        before = self.state
        if command == NmtCommand.RESET:
            return self.boot()
        if command == NmtCommand.ENABLE:
            if self.state not in (NodeState.READY, NodeState.OPERATIONAL):
                self.counters.nmt_refused += 1
                return []
            self.enabled = True
            self.state = NodeState.OPERATIONAL
            self.periods_without_command = 0
        elif command == NmtCommand.DISABLE:
            self.enabled = False
            self.torque = 0.0
            if self.state == NodeState.OPERATIONAL:
                self.state = NodeState.READY
        elif command == NmtCommand.BRAKE_ON:
            self.brake = True
            self.torque = 0.0  # a drive does not push against its own brake
        elif command == NmtCommand.BRAKE_OFF:
            if self.state == NodeState.FAULT:
                self.counters.nmt_refused += 1  # a faulted drive keeps the arm held
                return []
            self.brake = False
            self.periods_without_command = 0
        elif command == NmtCommand.CLEAR_FAULT:
            if self.state != NodeState.FAULT:
                return []
            self.state = NodeState.READY
            self.watchdog_tripped = False
            self.fault_code = FaultCode.NONE
        else:
            self.counters.nmt_refused += 1
            return []
        return [self.state] if self.state != before else []

    def trip(self, code: int) -> None:
        """Enter fault: zero torque, brake on, disabled. The caller sends FAULT and the heartbeat."""
        self.state = NodeState.FAULT
        self.enabled = False
        self.brake = True
        self.torque = 0.0
        self.fault_code = code
        if code == FaultCode.WATCHDOG:
            self.watchdog_tripped = True
            self.counters.watchdog_trips += 1

    def tick(self) -> bool:
        """One SYNC period has passed; True if the watchdog trips now."""
        if self.state != _OPERATIONAL or self.brake:  # not self.drives, written out (every SYNC)
            return False
        self.periods_without_command += 1
        if self.periods_without_command >= self.watchdog_periods:
            self.trip(FaultCode.WATCHDOG)
            return True
        return False

    # --- outputs -------------------------------------------------------------------------------
    def counts(self, q: float) -> int:
        """The decoder's count at joint angle q (EncoderScale.to_counts: the count below, not rounded)."""
        return self.encoder.to_counts(q)

    STATUS_FIELDS = ("enabled", "brake_engaged", "fault", "watchdog_tripped")

    def enc_state(self, counts: int, counter: int) -> tuple:
        """This SYNC's ENC_STATE: the count modulo the wire's width, the status bits, the SYNC's counter.

        Made from the tuple of its fields in order (NamedTuple's keywords cost more a frame, its __new__
        is a Python call): node, count, the bits of STATUS_FIELDS (the catalogue's order), counter.
        """
        return _new_message(_ENC_STATE, (self.node_id, wire_count(counts), self.enabled, self.brake,
                                         self.state == NodeState.FAULT, self.watchdog_tripped, counter))

    def next_heartbeat_counter(self) -> int:
        value = self.heartbeat_counter
        self.heartbeat_counter = (value + 1) % _HEARTBEAT_MODULO
        return value
