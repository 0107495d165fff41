"""The message catalogue: `uarm.dbc` read once with cantools, checked, and turned into plain specs.

The specs are cached as JSON (firmware_protocol.speccache), keyed by the DBC's bytes and this module's
source, so a start reads them without importing cantools; `Catalogue.database` loads cantools when asked.

The DBC defines every message once, node-agnostic (node 0). A node-addressed message (attribute
UarmNodeAddressed = 1) goes on the bus at base id + node id, CANopen style, so one definition serves
every node. Three project attributes carry what a DBC has no word for: UarmNodeAddressed, UarmNodeMin
and the database's UarmNodeMax (which node ids a message accepts), UarmSchedule (sent every SYNC
cycle, periodically, or on an event), UarmJointSlots (how many joints one frame serves) and UarmEnum
(the IntEnum a signal's VAL_ table becomes).
"""

from __future__ import annotations

import enum
import functools
import hashlib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Literal

from . import speccache
from .errors import CatalogueError, UnknownFrameError, UnknownMessageError, frame_label

DBC_PATH = Path(__file__).with_name("uarm.dbc")
MAX_CLASSIC_ID = 0x7FF

if TYPE_CHECKING:
    import cantools

Kind = Literal["bool", "int", "float", "enum"]
Schedule = Literal["cycle", "periodic", "event"]


@dataclass(frozen=True)
class SignalSpec:
    """One field of a message. `start` is the little-endian bit position of its least significant bit."""

    name: str
    start: int
    length: int
    signed: bool
    scale: float
    offset: float
    minimum: float
    maximum: float
    unit: str
    kind: Kind
    choices: Mapping[int, str] | None = None
    enum: str | None = None
    comment: str = ""

    @property
    def raw_min(self) -> int:
        return -(1 << (self.length - 1)) if self.signed else 0

    @property
    def raw_max(self) -> int:
        return (1 << (self.length - 1)) - 1 if self.signed else (1 << self.length) - 1


@dataclass(frozen=True)
class MessageSpec:
    """One message: its layout, which nodes send it and how often, and which node ids it accepts."""

    name: str
    base_id: int
    length: int
    signals: tuple[SignalSpec, ...]
    node_addressed: bool
    node_min: int
    node_max: int
    senders: tuple[str, ...]
    schedule: Schedule
    comment: str = ""
    joint_slots: int = 0  # joints served by one frame (TORQUE_CMD: 3); 0 = not a per-joint message
    _by_name: Mapping[str, SignalSpec] = field(default_factory=dict, repr=False, compare=False)

    @property
    def field_names(self) -> tuple[str, ...]:
        """The fields of the typed message: `node` first for a node-addressed message, then the signals."""
        names = tuple(s.name for s in self.signals)
        return ("node", *names) if self.node_addressed else names

    def frame_id(self, node: int = 0) -> int:
        if not self.node_addressed:
            if node != 0:
                raise UnknownFrameError(
                    f"{self.name} (0x{self.base_id:03X}) is not node-addressed; got node {node}"
                )
            return self.base_id
        if not isinstance(node, int) or not self.node_min <= node <= self.node_max:
            raise UnknownFrameError(
                f"{self.name} (0x{self.base_id:03X} + node): field node: {node!r} outside "
                f"[{self.node_min}, {self.node_max}]"
            )
        return self.base_id + node

    @property
    def slot_signals(self) -> tuple[SignalSpec, ...]:
        """The per-joint signals, slot k for the k-th joint: the first `joint_slots` in bit order.

        Named here once so no reader finds them by a name prefix; the catalogue checks at load that they
        share one layout (a drive reads any slot the same way).
        """
        return self.signals[: self.joint_slots]

    def signal(self, name: str) -> SignalSpec:
        try:
            return self._by_name[name]
        except KeyError:
            raise UnknownMessageError(f"{self.name} has no signal {name!r}") from None


class Catalogue:
    """Every message of the rig, by name and by frame id (node included)."""

    def __init__(self, path: Path, messages: Mapping[str, MessageSpec], node_max: int,
                 database: cantools.database.can.Database | None = None, key: str = "") -> None:
        self.path = path
        self.key = key  # the cache key of its specs: a hash of the DBC's bytes and of the code reading them
        self.node_max = node_max
        self.messages: Mapping[str, MessageSpec] = MappingProxyType(dict(messages))
        self.enums: Mapping[str, type[enum.IntEnum]] = MappingProxyType(_build_enums(self.messages.values()))
        self._by_id = _id_plan(self.messages.values())
        self._database = database

    @property
    def database(self) -> cantools.database.can.Database:
        """The node-agnostic cantools database (C generation, cross-checks), read from the DBC when asked."""
        if self._database is None:
            self._database = _read_dbc(self.path)
        return self._database

    def __iter__(self) -> Iterator[MessageSpec]:
        return iter(self.messages.values())

    def spec(self, name: str) -> MessageSpec:
        try:
            return self.messages[name]
        except KeyError:
            known = ", ".join(self.messages)
            raise UnknownMessageError(f"unknown message {name!r} (the catalogue has {known})") from None

    def frame_id(self, name: str, node: int = 0) -> int:
        """The id on the bus of message `name` from (or to) `node`."""
        return self.spec(name).frame_id(node)

    def lookup(self, frame_id: int) -> tuple[MessageSpec, int]:
        """(spec, node) of a frame id seen on the bus; node is 0 for a message that is not node-addressed."""
        try:
            return self._by_id[frame_id]
        except (KeyError, TypeError):
            shown = f"0x{frame_id:03X}" if isinstance(frame_id, int) else repr(frame_id)
            raise UnknownFrameError(f"unknown frame id {shown}: no message of the catalogue has it") from None

    def numbered(self, names: tuple[str, ...], stem: str) -> tuple[tuple[str, ...], ...]:
        """The `<stem>_k` signals each message of `names` holds, k = 1, 2, ... running across them in order.

        How a quantity split over several frames (the DAQ's six channels over DAQ_A and DAQ_B) is split:
        read from the catalogue so no reader slices it by position.
        """
        split = tuple(
            tuple(s.name for s in self.spec(n).signals if s.name.startswith(f"{stem}_")) for n in names
        )
        got = [name for part in split for name in part]
        if got != [f"{stem}_{k}" for k in range(1, len(got) + 1)]:
            where = "/".join(names)
            raise CatalogueError(f"{where}: {stem}_k signals must run 1, 2, ... in order; got {got}")
        return split

    def cycle_messages(self, sender: str) -> tuple[str, ...]:
        """The messages node `sender` alone sends at every SYNC (UarmSchedule cycle), in id order."""
        sent = [m for m in self.messages.values() if m.senders == (sender,) and m.schedule == "cycle"]
        return tuple(m.name for m in sorted(sent, key=lambda m: m.base_id))

    def frame_ids(self) -> Mapping[int, tuple[MessageSpec, int]]:
        """Every valid frame id, for dispatch tables."""
        return MappingProxyType(self._by_id)


def _attr(obj: object, name: str, database: cantools.database.can.Database) -> object:
    """A DBC attribute of a message or signal, or the definition's default; ENUM values come back as text."""
    definition = database.dbc.attribute_definitions.get(name) if database.dbc else None
    dbc = getattr(obj, "dbc", None)
    attrs = dbc.attributes if dbc is not None else {}
    if name in attrs:
        value = attrs[name].value
        if definition is not None and definition.type_name == "ENUM" and isinstance(value, int):
            return definition.choices[value]
        return value
    return definition.default_value if definition is not None else None


def _signal_spec(msg_name: str, sig: cantools.database.can.Signal, database) -> SignalSpec:
    from cantools.database.conversion import IdentityConversion, LinearConversion, NamedSignalConversion

    where = f"{msg_name}.{sig.name}"
    if sig.byte_order != "little_endian" or sig.is_float or sig.multiplexer_ids:
        raise CatalogueError(f"{where}: only little-endian, integer, non-multiplexed signals are supported")
    conv = sig.conversion
    enum_name = _attr(sig, "UarmEnum", database) or None
    if isinstance(conv, NamedSignalConversion):
        if conv.scale != 1 or conv.offset != 0 or sig.is_signed or not enum_name:
            raise CatalogueError(f"{where}: a VAL_ table needs an unsigned, unscaled signal and a UarmEnum")
        kind: Kind = "enum"
    elif isinstance(conv, IdentityConversion):
        kind = "bool" if sig.length == 1 and not sig.is_signed else "int"
    elif isinstance(conv, LinearConversion):
        kind = "float"
    else:  # LinearIntegerConversion: integer scale != 1 rounds differently; not needed, so refused
        raise CatalogueError(f"{where}: integer scale {conv.scale} / offset {conv.offset} is not supported")
    if not sig.name.isidentifier() or sig.name.startswith("_") or sig.name == "node":
        raise CatalogueError(f"{where}: signal names must be identifiers, not 'node', not starting with '_'")
    lo = sig.minimum if sig.minimum is not None else None
    hi = sig.maximum if sig.maximum is not None else None
    raw_lo = -(1 << (sig.length - 1)) if sig.is_signed else 0
    raw_hi = (1 << (sig.length - 1)) - 1 if sig.is_signed else (1 << sig.length) - 1
    phys_lo, phys_hi = sorted((raw_lo * conv.scale + conv.offset, raw_hi * conv.scale + conv.offset))
    lo = phys_lo if lo is None else lo
    hi = phys_hi if hi is None else hi
    tol = abs(conv.scale) * 1e-6
    if lo < phys_lo - tol or hi > phys_hi + tol or lo > hi:
        raise CatalogueError(
            f"{where}: range [{lo}, {hi}] does not fit its {sig.length} bits [{phys_lo}, {phys_hi}]"
        )
    choices = None
    if kind == "enum":
        choices = MappingProxyType({int(k): str(v) for k, v in conv.choices.items()})
    if kind in ("int", "bool", "enum"):
        lo, hi = int(lo), int(hi)
    return SignalSpec(
        name=sig.name, start=sig.start, length=sig.length, signed=sig.is_signed, scale=conv.scale,
        offset=conv.offset, minimum=lo, maximum=hi, unit=sig.unit or "", kind=kind, choices=choices,
        enum=enum_name if kind == "enum" else None, comment=sig.comment or "",
    )


def _message_spec(msg: cantools.database.can.Message, database, node_max: int) -> MessageSpec:
    if msg.is_extended_frame or msg.is_container or msg.is_multiplexed():
        raise CatalogueError(f"{msg.name}: only classic 11-bit, plain messages are supported")
    signals = tuple(_signal_spec(msg.name, s, database) for s in sorted(msg.signals, key=lambda s: s.start))
    used = 0
    for s in signals:
        bits = ((1 << s.length) - 1) << s.start
        if used & bits or s.start + s.length > 8 * msg.length:
            raise CatalogueError(f"{msg.name}.{s.name}: overlaps a signal or runs past byte {msg.length}")
        used |= bits
    joint_slots = int(_attr(msg, "UarmJointSlots", database) or 0)
    slots = signals[:joint_slots]
    layouts = {(s.length, s.signed, s.scale, s.offset, s.unit, s.kind) for s in slots}
    if len(slots) < joint_slots or len(layouts) > 1:
        raise CatalogueError(
            f"{msg.name}: UarmJointSlots {joint_slots} needs its first {joint_slots} signals (in bit order) "
            f"to be joint slots of one layout; got {[s.name for s in slots]}"
        )
    addressed = bool(_attr(msg, "UarmNodeAddressed", database))
    node_min = int(_attr(msg, "UarmNodeMin", database)) if addressed else 0
    return MessageSpec(
        name=msg.name, base_id=msg.frame_id, length=msg.length, signals=signals, node_addressed=addressed,
        node_min=node_min, node_max=node_max if addressed else 0, senders=tuple(msg.senders),
        schedule=str(_attr(msg, "UarmSchedule", database)), comment=msg.comment or "",
        joint_slots=joint_slots,
        _by_name=MappingProxyType({s.name: s for s in signals}),
    )


def _id_plan(specs) -> dict[int, tuple[MessageSpec, int]]:
    """Every (message, node) to its frame id; two of them on one id is a catalogue error."""
    plan: dict[int, tuple[MessageSpec, int]] = {}
    for spec in specs:
        nodes = range(spec.node_min, spec.node_max + 1) if spec.node_addressed else (0,)
        for node in nodes:
            fid = spec.base_id + node
            if fid in plan or fid > MAX_CLASSIC_ID:
                other = plan.get(fid)
                clash = f"collides with {other[0].name} node {other[1]}" if other else "is above 0x7FF"
                raise CatalogueError(f"{frame_label(spec.name, fid, node)} {clash}")
            plan[fid] = (spec, node)
    return plan


def _build_enums(specs) -> dict[str, type[enum.IntEnum]]:
    """One IntEnum per UarmEnum name; signals sharing a name must share the table."""
    tables: dict[str, tuple[str, Mapping[int, str]]] = {}
    for spec in specs:
        for s in spec.signals:
            if s.kind != "enum":
                continue
            where = f"{spec.name}.{s.name}"
            if s.enum in tables and dict(tables[s.enum][1]) != dict(s.choices):
                raise CatalogueError(f"{where}: VAL_ table differs from {tables[s.enum][0]}'s for {s.enum}")
            tables.setdefault(s.enum, (where, s.choices))
    enums = {}
    for name, (where, choices) in tables.items():
        members = {label.upper(): value for value, label in sorted(choices.items())}
        if not all(m.isidentifier() for m in members):
            raise CatalogueError(f"{where}: VAL_ labels must be identifiers, got {list(choices.values())}")
        enums[name] = enum.IntEnum(name, members, module=__name__)
    return enums


def _read_dbc(p: Path) -> cantools.database.can.Database:
    import cantools

    try:
        return cantools.database.load_file(str(p), database_format="dbc", strict=True)
    except OSError as exc:
        raise CatalogueError(f"cannot read {p}: {exc.strerror}") from None
    except Exception as exc:  # cantools raises several unrelated types for a malformed file
        raise CatalogueError(f"{p}: not a valid DBC: {exc}") from None


def _specs_of(database: cantools.database.can.Database) -> tuple[dict[str, MessageSpec], int]:
    attrs = database.dbc.attributes if database.dbc else {}
    node_max = int(attrs["UarmNodeMax"].value) if "UarmNodeMax" in attrs else 31
    return {m.name: _message_spec(m, database, node_max) for m in database.messages}, node_max


def _to_json(messages: Mapping[str, MessageSpec], node_max: int) -> dict[str, Any]:
    def signal(s: SignalSpec) -> dict[str, Any]:
        d = {k: getattr(s, k) for k in SignalSpec.__dataclass_fields__}
        d["choices"] = None if s.choices is None else {str(k): v for k, v in s.choices.items()}
        return d

    def message(m: MessageSpec) -> dict[str, Any]:
        d = {k: getattr(m, k) for k in MessageSpec.__dataclass_fields__ if k != "_by_name"}
        d["signals"] = [signal(s) for s in m.signals]
        return d

    return {"node_max": node_max, "messages": [message(m) for m in messages.values()]}


def _from_json(data: dict[str, Any]) -> tuple[dict[str, MessageSpec], int]:
    messages = {}
    for m in data["messages"]:
        signals = tuple(
            SignalSpec(**{**s, "choices": None if s["choices"] is None
                          else MappingProxyType({int(k): v for k, v in s["choices"].items()})})
            for s in m["signals"])
        messages[m["name"]] = MessageSpec(**{**m, "signals": signals, "senders": tuple(m["senders"])},
                                          _by_name=MappingProxyType({s.name: s for s in signals}))
    return messages, int(data["node_max"])


@functools.lru_cache(maxsize=4)
def load_catalogue(path: str | Path | None = None) -> Catalogue:
    """Read and check a DBC (default: the package's uarm.dbc). Cached: the file is parsed once, and its
    checked specs are kept on disk for the next start, keyed by the DBC's bytes and this code."""
    p = Path(path) if path is not None else DBC_PATH
    try:
        dbc = p.read_bytes()
    except OSError as exc:
        raise CatalogueError(f"cannot read {p}: {exc.strerror}") from None
    key = hashlib.sha256(dbc + b"\0" + Path(__file__).read_bytes() + speccache.cantools_stamp()).hexdigest()
    cached = speccache.load("catalogue", key)
    if cached is not None:
        try:
            messages, node_max = _from_json(cached)
            return Catalogue(p, messages, node_max, key=key)
        except (KeyError, TypeError, ValueError, AttributeError, CatalogueError):
            pass  # a file of another shape under the right name: parsed again below, and rewritten
    database = _read_dbc(p)
    messages, node_max = _specs_of(database)
    catalogue = Catalogue(p, messages, node_max, database, key=key)  # checks ids and enums, then cached
    speccache.store("catalogue", key, _to_json(messages, node_max))
    return catalogue


CATALOGUE = load_catalogue()
# The DAQ's sample at every SYNC, split over these frames (channels and flags by CATALOGUE.numbered)
DAQ_MESSAGES = CATALOGUE.cycle_messages("DAQ")
