"""How the host reaches the rig: a python-can bus or a pyserial URL, and the cycle's timing."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, model_validator

from .base import Section

RATE_MAX_HZ = 10_000.0
WAIT_MAX_S = 60.0  # every wait is bounded; a minute is longer than any start-up needs


class CanBusConfig(Section):
    interface: str = Field("virtual", min_length=1, max_length=64)
    channel: str = Field("uarm", min_length=1, max_length=256)
    bitrate: int = Field(1_000_000, gt=0, le=8_000_000, description="bit/s (CAN FD tops out at 8 Mbit/s)")
    fd: bool = False
    options: dict[str, Any] = Field(default_factory=dict, description="any further python-can keyword")


class SerialBusConfig(Section):
    url: str = Field("loop://", min_length=1, max_length=256)
    baudrate: int = Field(2_000_000, gt=0, le=100_000_000)


class BusConfig(Section):
    kind: Literal["can", "serial"] = "can"
    can: CanBusConfig = CanBusConfig()
    serial: SerialBusConfig = SerialBusConfig()
    load_ceiling: float = Field(0.8, gt=0, le=1.0, description="worst-case bus load allowed, fraction")


class TimingConfig(Section):
    rate_hz: float = Field(
        1000.0, gt=0, le=RATE_MAX_HZ, description="control rate; a cycle of SYNC, 5 answers and a command "
        "takes ~0.5 ms at 1 Mbit/s, so 10 kHz is beyond any bus (rig bus-load gives the real bound)"
    )
    deadline_fraction: float = Field(
        0.8, gt=0, lt=1, description="state frames must arrive within this fraction of the period"
    )
    lockstep_timeout_s: float = Field(
        0.5, gt=0, le=WAIT_MAX_S, description="in lockstep (simulation), longest wait for a cycle's frames"
    )
    configure_timeout_s: float = Field(
        2.0, gt=0, le=WAIT_MAX_S, description="wait for every node's heartbeat"
    )
    heartbeat_period_s: float = Field(0.1, gt=0, le=10.0)
    spin_s: float = Field(2e-4, ge=0, description="last part of the period spent spinning, not sleeping")

    @model_validator(mode="after")
    def _spin(self) -> TimingConfig:
        if self.spin_s >= self.period:
            raise ValueError(f"spin_s {self.spin_s} s is not shorter than the period {self.period:.6g} s")
        if self.heartbeat_period_s < self.period:
            raise ValueError(f"heartbeat_period_s {self.heartbeat_period_s} s is shorter than the period "
                             f"{self.period:.6g} s")
        return self

    @property
    def period(self) -> float:
        return 1.0 / self.rate_hz
