"""The one small interface every transport offers the HAL: frames in, frames out, a tap, statistics.

The HAL never knows which bus it has: a python-can bus (CAN of any kind) or a pyserial URL carrying the
framed protocol. Both hand it (frame id, payload) pairs and count what they had to throw away.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import NamedTuple

import can

Tap = Callable[[can.Message], None]


class Frame(NamedTuple):
    """One received frame: 11-bit id, payload, receive time (s, host clock as the interface gives it)."""

    id: int
    data: bytes
    timestamp: float


class Transport(ABC):
    """send / recv(timeout) / close, usable as a context manager that always closes.

    `tap`, when set, is called with every frame sent (is_rx False) and received (is_rx True, error frames
    included) as a can.Message, so a logger can write the bus trace in a python-can format.
    """

    name: str = "transport"

    def __init__(self) -> None:
        self.tap: Tap | None = None
        self._counts: dict[str, int] = {"sent": 0, "received": 0}
        self._closed = False

    @abstractmethod
    def send(self, frame_id: int, data: bytes) -> None:
        """Queue one frame; raises RigError if the bus refuses it."""

    @abstractmethod
    def recv(self, timeout: float) -> Frame | None:
        """The next good frame, or None once `timeout` seconds have passed without one."""

    @abstractmethod
    def _close(self) -> None: ...

    @property
    def stats(self) -> dict[str, int]:
        """A snapshot of the counters: frames sent and received, and what was discarded and why."""
        return dict(self._counts)

    def _count(self, key: str, n: int = 1) -> None:
        self._counts[key] = self._counts.get(key, 0) + n

    def _tap(
        self,
        frame_id: int,
        data: bytes,
        *,
        rx: bool,
        timestamp: float | None = None,
        is_error_frame: bool = False,
    ) -> None:
        if self.tap is not None:
            self.tap(
                can.Message(
                    timestamp=time.time() if timestamp is None else timestamp,
                    arbitration_id=frame_id,
                    data=data,
                    is_extended_id=False,
                    is_rx=rx,
                    is_error_frame=is_error_frame,
                    channel=self.name,
                )
            )

    @property
    def closed(self) -> bool:
        return self._closed

    def close(self) -> None:
        """Release the bus or port; safe to call twice."""
        if not self._closed:
            self._closed = True
            self._close()

    def __enter__(self) -> Transport:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
