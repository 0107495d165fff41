"""Faults to inject into the simulated rig (sim_backend.faults), as YAML `faults:` entries or `--fault`.

Only data lives here (rig never imports sim_backend); each entry is one kind with its own fields, chosen by
`kind`, so a wrong field is an error naming its key path (faults.0.rate). Times are simulated time in s
(SYNC count x period), so a fault run is as reproducible as any other: the same seed, the same frames.
`node` names a configured node: a joint's name, "daq", or a node id (resolved with the whole config, in
rig.config.root).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

import yaml
from pydantic import Field, model_validator

from rig.names import FAULT_KINDS  # noqa: F401  (re-exported: the config's callers name it here)
from rig.yamlfile import Refused, parse_yaml

from .base import Section, one_of

Direction = Literal["to_host", "to_nodes", "both"]
NodeRef = str | int


class _Window(Section):
    after: float = Field(0.0, ge=0, description="s, simulated time the fault starts")
    until: float | None = Field(None, description="s, simulated time it ends (null: never)")

    @model_validator(mode="after")
    def _ordered(self) -> _Window:
        if self.until is not None and self.until <= self.after:
            raise ValueError(f"until ({self.until} s) must be after after ({self.after} s)")
        return self


class _FrameFault(_Window):
    rate: float = Field(1.0, ge=0, le=1, description="probability per frame (seeded)")
    node: NodeRef | None = Field(None, description="only frames from/to this node (null: any)")
    frame: str | None = Field(None, description="only this message, e.g. HEARTBEAT, ENC_STATE (null: any)")
    direction: Direction = "to_host"


class DropFault(_FrameFault):
    """Frames lost on the bus."""

    kind: Literal["drop"]


class DelayFault(_FrameFault):
    """Frames held back for `cycles` SYNC periods: they arrive with an old counter (stale)."""

    kind: Literal["delay"]
    cycles: int = Field(1, ge=1, le=1000)


class DuplicateFault(_FrameFault):
    """Frames delivered twice."""

    kind: Literal["duplicate"]


class ReorderFault(_FrameFault):
    """The frames of one answer delivered in reverse order."""

    kind: Literal["reorder"]


class CorruptFault(_Window):
    """Bytes flipped on the serial link (COBS + CRC-16 framing): a hit frame fails its CRC and is lost."""

    kind: Literal["corrupt"]
    rate: float = Field(ge=0, le=1, description="probability per byte")


class SilentFault(_Window):
    """A node stops sending anything (state frames, heartbeats, faults); it still receives."""

    kind: Literal["silent"]
    node: NodeRef


class EncoderJumpFault(_Window):
    """A joint's encoder count jumps by `counts` (missed or spurious edges) and keeps the offset."""

    kind: Literal["encoder_jump"]
    node: NodeRef
    counts: int = Field(ge=-(1 << 23), le=(1 << 23) - 1, description="within ENC_STATE's 24-bit count")


class SensorStuckFault(_Window):
    """A DAQ channel (1..6) keeps reading one code: `value`, or its last reading before `after`."""

    kind: Literal["sensor_stuck"]
    channel: int = Field(ge=1, le=6)
    value: int | None = Field(None, description="an ADC code within sensor.adc_bits (null: hold the last)")


class SensorSaturatedFault(_Window):
    """A DAQ channel (1..6) at its ADC rail (sign +1 or -1) with its saturation flag set."""

    kind: Literal["sensor_saturated"]
    channel: int = Field(ge=1, le=6)
    sign: one_of(1, -1) = 1


class DriveFault(_Window):
    """A joint's drive faults at `after`: zero torque, brake on, FAULT(code) sent, as its firmware would."""

    kind: Literal["drive_fault"]
    node: NodeRef
    code: str = Field("overcurrent", description="a FaultCode of the catalogue, e.g. overcurrent, encoder")

    @model_validator(mode="after")
    def _known_code(self) -> DriveFault:
        _check_enum_name("code", self.code, "FaultCode", "a fault code", skip_zero=True)
        return self


class BusOffFault(_Window):
    """The bus stops delivering in both directions (as after bus-off): the drives' watchdogs must act."""

    kind: Literal["bus_off"]


class EstopFault(_Window):
    """A node asserts its ESTOP input frame at `after` (a button, a limit switch)."""

    kind: Literal["estop"]
    node: NodeRef
    source: str = Field("button", description="an EstopSource of the catalogue, e.g. button, limit_switch")

    @model_validator(mode="after")
    def _known_source(self) -> EstopFault:
        _check_enum_name("source", self.source, "EstopSource", "an e-stop source")
        return self


def _check_enum_name(key: str, value: str, enum: str, what: str, *, skip_zero: bool = False) -> None:
    """`value` must name a member of the catalogue's IntEnum `enum` (case-insensitive)."""
    from firmware_protocol.catalogue import CATALOGUE

    names = [m.name.lower() for m in CATALOGUE.enums[enum] if not (skip_zero and m.value == 0)]
    if value.lower() not in names:
        raise ValueError(f"{key} {value!r} is not {what}; expected one of {', '.join(names)}")


FaultConfig = Annotated[
    DropFault | DelayFault | DuplicateFault | ReorderFault | CorruptFault | SilentFault | EncoderJumpFault
    | SensorStuckFault | SensorSaturatedFault | DriveFault | BusOffFault | EstopFault,
    Field(discriminator="kind"),
]

# FAULT_KINDS (rig.names) names these kinds in this order; tests/faults/test_fault_config.py holds them equal


def parse_fault_arg(text: str) -> dict[str, Any]:
    """`KIND[:KEY=VALUE,...]` (the `rig run --fault` syntax) -> a `faults:` entry; values read as YAML."""
    kind, _, rest = text.partition(":")
    entry: dict[str, Any] = {"kind": kind.strip()}
    for item in filter(None, (p.strip() for p in rest.split(","))):
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ValueError(f"--fault {text!r}: {item!r} is not KEY=VALUE")
        if key in entry:
            raise ValueError(f"--fault {text!r}: {key} given twice")
        try:  # read as a config file's value is: 0x5 or yes refused, not silently 5 or true
            entry[key] = parse_yaml(value) if value.strip() else value
        except Refused as exc:
            why = str(exc).removeprefix("(top level): ").removesuffix(" (line 1)")
            raise ValueError(f"--fault {text!r}: {key}: {why}") from None
        except yaml.YAMLError:
            entry[key] = value
    return entry
