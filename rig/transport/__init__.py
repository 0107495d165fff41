"""Transports: how frames reach the rig. `open_transport(cfg)` picks the one cfg.bus.kind names."""

from __future__ import annotations

from rig.config import RigConfig

from .base import Frame, Tap, Transport
from .can_bus import CanTransport


def open_transport(cfg: RigConfig) -> Transport:
    """Open the bus of cfg.bus (kind can: any python-can interface; kind serial: a pyserial URL)."""
    if cfg.bus.kind == "serial":
        from .serial_port import SerialTransport

        return SerialTransport.open(cfg.bus.serial)
    return CanTransport.open(cfg.bus.can)


__all__ = ["CanTransport", "Frame", "Tap", "Transport", "open_transport"]
