"""The seam where fault injection (a later issue) plugs in; nothing here injects a fault by default.

Two places, both called with the simulated time t (s):
- a `FrameFilter` sees every batch of frames the rig is about to send and returns what really goes out:
  drop, delay (keep and return later), duplicate, corrupt, or a bus-off (return nothing);
- `NodeHooks` see each node's measurement before it is encoded and may silence a node, make an
  encoder jump, hold a DAQ channel stuck or saturated, or order a drive fault at t.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

Frame = tuple[int, bytes]


class FrameFilter(Protocol):
    def __call__(self, t: float, frames: list[Frame]) -> list[Frame]: ...


class NodeHooks:
    """No-op hooks: every method returns its input unchanged. Subclass to inject a fault."""

    def silent(self, t: float, node_id: int) -> bool:
        """True: the node neither answers nor heartbeats (it still hears the bus)."""
        return False

    def encoder_counts(self, t: float, node_id: int, counts: int) -> int:
        return counts

    def daq_counts(
        self, t: float, counts: np.ndarray, saturated: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        return counts, saturated

    def drive_fault(self, t: float, node_id: int) -> int | None:
        """A FaultCode to trip the drive with now, or None."""
        return None
