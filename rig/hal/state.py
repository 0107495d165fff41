"""What one cycle of the HAL returns: a single immutable snapshot of the rig.

Arrays are read-only numpy arrays, so a consumer (controller, logger) cannot change what another sees.
Values of a frame that did not arrive this cycle are held from the last cycle that had it (NaN before the
first) and the frame is named in `missing`; the safety layer decides what a run of misses means.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from rig.devices.node import EstopRecord, FaultRecord


def build(cls: type, fields: dict[str, object]) -> object:
    """Make a frozen dataclass without its __init__ (which sets each field through object.__setattr__):
    about 4x faster, and the HAL builds one every cycle. Callers pass every field, as a dict (a literal at
    the call site: no keyword matching)."""
    obj = object.__new__(cls)
    obj.__dict__.update(fields)
    return obj


class NodeStatus(NamedTuple):
    """Immutable, and made as a tuple: the HAL makes one per node every cycle (a frozen dataclass costs
    more each)."""

    name: str
    node_id: int
    state: int | None  # the catalogue's node-state enum from the last heartbeat (None: none seen yet)
    enabled: bool  # drives: ENC_STATE status bits; the DAQ: heartbeat state is operational
    brake: bool
    fault: bool
    watchdog: bool
    heartbeat_age: float  # s since the last heartbeat, in the clock's time (inf: never)
    last_fault: FaultRecord | None


@dataclass(frozen=True)
class FrameCounts:
    """Running totals since configure: what the HAL counted and ignored instead of acting on."""

    missing: int = 0  # expected state frames that had not arrived by the deadline
    stale: int = 0  # state frames carrying another cycle's counter
    duplicate: int = 0  # a second state frame of the same kind in one cycle
    unknown: int = 0  # ids not in the catalogue, or of a node that is not configured, or host-bound
    bad: int = 0  # known ids that failed to decode (wrong length, out-of-range field)
    faults: int = 0  # FAULT frames received
    torque_clamps: int = 0  # torque commands saturated at a limit
    bus_errors: int = 0  # dropped by the transport: CAN error/remote/29-bit frames, serial CRC/framing errors


@dataclass(frozen=True)
class RigState:
    cycle: int  # index since activate
    t: float  # s, the clock's time of this cycle's SYNC
    counter: int  # the SYNC counter sent (cycle mod the counter's range)
    q: np.ndarray  # (n,) rad, joint angles
    counts: np.ndarray  # (n,) unwrapped encoder counts
    daq_counts: np.ndarray  # (6,) raw ADC codes
    forces: np.ndarray  # (6,) N, differential forces F1..F6 after zero offsets
    wrench: np.ndarray  # (6,) [Fx, Fy, Fz, Mx, My, Mz] at the sensor, N and N·m
    wrench_valid: bool  # both DAQ frames fresh this cycle and no channel saturated
    saturated: np.ndarray  # (6,) bool, per channel
    nodes: tuple[NodeStatus, ...]  # joints in config order, then the DAQ
    missing: tuple[str, ...]  # e.g. ("joint2/ENC_STATE", "daq/DAQ_B")
    stale: tuple[str, ...]  # state frames of another cycle received while collecting this one
    faults: tuple[FaultRecord, ...]  # FAULT frames received while collecting this cycle
    totals: FrameCounts
    overruns: int  # cycles the clock began late (wall clock only)
    estops: tuple[EstopRecord, ...] = ()  # ESTOP frames received while collecting this cycle (rig.safety)
    late: float = 0.0  # s the cycle began after its slot (wall clock; 0 in lockstep)

    @property
    def lam(self) -> np.ndarray:
        """λ of Section 7.1: the constraint forces [Fx, Mz] in the sensor frame (wrench axes 0 and 5)."""
        return self.wrench[[0, 5]]

    @property
    def complete(self) -> bool:
        """Every expected frame of this cycle arrived in time."""
        return not self.missing
