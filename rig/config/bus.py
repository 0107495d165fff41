"""How the host reaches the rig: a python-can bus or a pyserial URL, and the cycle's timing."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field

from .base import Section


class CanBusConfig(Section):
    interface: str = "virtual"
    channel: str = "uarm"
    bitrate: int = Field(1_000_000, gt=0, description="bit/s")
    fd: bool = False
    options: dict[str, Any] = Field(default_factory=dict, description="any further python-can keyword")


class SerialBusConfig(Section):
    url: str = "loop://"
    baudrate: int = Field(2_000_000, gt=0)


class BusConfig(Section):
    kind: Literal["can", "serial"] = "can"
    can: CanBusConfig = CanBusConfig()
    serial: SerialBusConfig = SerialBusConfig()
    load_ceiling: float = Field(0.8, gt=0, le=1.0, description="worst-case bus load allowed, fraction")


class TimingConfig(Section):
    rate_hz: float = Field(1000.0, gt=0, description="control rate")
    deadline_fraction: float = Field(
        0.8, gt=0, lt=1, description="state frames must arrive within this fraction of the period"
    )
    lockstep_timeout_s: float = Field(
        0.5, gt=0, description="in lockstep (simulation), longest wait for a cycle's frames"
    )
    configure_timeout_s: float = Field(2.0, gt=0, description="wait for every node's heartbeat")
    heartbeat_period_s: float = Field(0.1, gt=0)
    spin_s: float = Field(2e-4, ge=0, description="last part of the period spent spinning, not sleeping")

    @property
    def period(self) -> float:
        return 1.0 / self.rate_hz
