"""What the host knows about one node from its heartbeats and fault frames (CANopen-like NMT slave)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class FaultRecord:
    """One FAULT frame as received: which node, the code (the catalogue's enum), its detail, when."""

    node: str
    node_id: int
    code: int
    detail: int
    state: int
    t: float

    def __str__(self) -> str:
        code = getattr(self.code, "name", self.code)
        return f"{self.node} (node {self.node_id}) fault {code} detail {self.detail} at t={self.t:.4f} s"


@dataclass(frozen=True)
class EstopRecord:
    """One ESTOP frame as received: which node, asserted or released, the source (the catalogue's enum)."""

    node: str
    node_id: int
    asserted: bool
    source: int
    t: float


class NodeMonitor:
    """Last heartbeat state and time, and the last fault of one configured node."""

    def __init__(self, name: str, node_id: int) -> None:
        self.name = name
        self.node_id = node_id
        self.state: int | None = None  # the catalogue's node-state enum once a heartbeat was seen
        self.heartbeat_t: float | None = None
        self.boot: int | None = None  # HEARTBEAT.boot: the node's power-ups, once a heartbeat was seen
        self.last_fault: FaultRecord | None = None

    def on_heartbeat(self, state: int, t: float, boot: int | None = None) -> None:
        self.state = state
        self.heartbeat_t = t
        if boot is not None:
            self.boot = boot

    def on_fault(self, record: FaultRecord) -> None:
        self.last_fault = record

    def heartbeat_age(self, t: float) -> float:
        return float("inf") if self.heartbeat_t is None else t - self.heartbeat_t

    @property
    def label(self) -> str:
        return f"{self.name} (node {self.node_id})"
