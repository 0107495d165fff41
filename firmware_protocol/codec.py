"""Typed messages and the fast codec, both generated from the catalogue when the package loads.

Every message of `uarm.dbc` is a NamedTuple class named like the message, reachable as
`messages.ENC_STATE` (or `message_type("ENC_STATE")`). A node-addressed message has `node` as its first
field; the other fields are the DBC's signals in bit order, in SI units (torques in N·m), raw ADC and
encoder counts as int, 1-bit flags as bool and VAL_ tables as the IntEnums below.

    encode(messages.TORQUE_CMD(torque_1=0.1, torque_2=0.0, torque_3=-0.05, counter=3)) -> (0x100, b"...")
    decode(0x182, b"\\x10\\x00\\x00\\x1b")  -> ENC_STATE(node=2, count=16, enabled=True, ...)

Both raise only `ProtocolError` subclasses, naming the frame and the field.
"""

from __future__ import annotations

import struct
import types
from collections.abc import Callable, Mapping
from typing import Any, NamedTuple

from . import _codegen, _explain
from .catalogue import CATALOGUE, Catalogue, MessageSpec
from .errors import SignalValueError, UnknownMessageError

Message = tuple  # every message is a NamedTuple made by _message_class

_PY_TYPES = {"bool": bool, "int": int, "float": float}


def _message_class(spec: MessageSpec, catalogue: Catalogue) -> type:
    fields: list[tuple[str, Any]] = [("node", int)] if spec.node_addressed else []
    for s in spec.signals:
        fields.append((s.name, catalogue.enums[s.enum] if s.kind == "enum" else _PY_TYPES[s.kind]))
    cls = NamedTuple(spec.name, fields)
    cls.__module__ = __name__
    cls.__doc__ = spec.comment or spec.name
    cls.spec = spec
    cls.frame_id = property(
        (lambda self: spec.base_id + self.node) if spec.node_addressed else (lambda self: spec.base_id),
        doc="The id of this frame on the bus.",
    )
    return cls


def _compile(spec: MessageSpec, cls: type, catalogue: Catalogue) -> tuple[Callable, Callable]:
    """(encode(message), make_decoder(node)) for one message, from generated source."""
    enums = catalogue.enums
    members = {s.name: {e.value: e for e in enums[s.enum]} for s in spec.signals if s.kind == "enum"}
    length_error, choice_error = _explain.make_decode_errors(spec)
    env: dict[str, Any] = {
        "_cls": cls, "_new": tuple.__new__, "_BOOL": (False, True), "_round": round, "_members": members,
        "_CATCH": _codegen.CATCH, "_StructError": struct.error, "_length_error": length_error,
        "_choice_error": choice_error,
    }
    env["_slow_encode"] = _explain.make_slow_encode(spec, env)
    source = _codegen.decoder_source(spec, env) + "\n\n" + _codegen.encoder_source(spec, env) + "\n"
    exec(compile(source, f"<firmware_protocol codec {spec.name}>", "exec"), env)  # noqa: S102 - our own source
    env["_encode"].__qualname__ = f"encode_{spec.name}"
    return env["_encode"], env["_make"]


def _build(catalogue: Catalogue):
    classes: dict[str, type] = {}
    encoders: dict[type, Callable] = {}
    decoders: dict[int, Callable] = {}
    for spec in catalogue:
        cls = _message_class(spec, catalogue)
        enc, make_decoder = _compile(spec, cls, catalogue)
        classes[spec.name], encoders[cls] = cls, enc
        nodes = range(spec.node_min, spec.node_max + 1) if spec.node_addressed else (0,)
        for node in nodes:
            decoders[spec.base_id + node] = make_decoder(node)
    return classes, encoders, decoders


_CLASSES, _ENCODERS, _DECODERS = _build(CATALOGUE)

#: The message classes by name: `messages.ENC_STATE(node=2, count=..., ...)`.
messages = types.SimpleNamespace(**_CLASSES)
MESSAGE_TYPES: Mapping[str, type] = types.MappingProxyType(_CLASSES)

NmtCommand = CATALOGUE.enums["NmtCommand"]
NodeState = CATALOGUE.enums["NodeState"]
FaultCode = CATALOGUE.enums["FaultCode"]
EstopSource = CATALOGUE.enums["EstopSource"]


def message_type(name: str) -> type:
    try:
        return _CLASSES[name]
    except KeyError:
        raise UnknownMessageError(f"unknown message {name!r} (the catalogue has {', '.join(_CLASSES)})") \
            from None


def encode(message: Message) -> tuple[int, bytes]:
    """(frame id, payload) of a typed message; a value the wire cannot carry raises SignalValueError."""
    try:
        encoder = _ENCODERS[type(message)]
    except KeyError:
        raise SignalValueError(
            f"cannot encode a {type(message).__name__}: not a message class of the catalogue"
        ) from None
    return encoder(message)


def encoder(message_type: type) -> Callable[[Message], tuple[int, bytes]]:
    """The compiled encoder of one message class (what encode() looks up each call), for a hot loop that
    sends the same messages every cycle; a class outside the catalogue raises SignalValueError as encode()."""
    try:
        return _ENCODERS[message_type]
    except (KeyError, TypeError):
        name = getattr(message_type, "__name__", repr(message_type))
        raise SignalValueError(f"no encoder for {name}: not a message class of the catalogue") from None


def decode(frame_id: int, data: bytes) -> Message:
    """The typed message of a frame seen on the bus (node taken from the frame id)."""
    try:
        decoder = _DECODERS[frame_id]
    except (KeyError, TypeError):
        CATALOGUE.lookup(frame_id)  # raises UnknownFrameError, worded in one place
        raise
    return decoder(data)


def decoder(frame_id: int) -> Callable[[bytes], Message]:
    """The compiled decoder of one frame id (what decode() looks up each call), for a hot loop that
    decodes the same ids every cycle; raises UnknownFrameError as decode() does."""
    try:
        return _DECODERS[frame_id]
    except (KeyError, TypeError):
        CATALOGUE.lookup(frame_id)
        raise


def generated_source(name: str) -> str:
    """The Python source of one message's codec, for reading and debugging."""
    spec = CATALOGUE.spec(name)
    env: dict[str, Any] = {"_members": {s.name: {} for s in spec.signals}}
    return _codegen.decoder_source(spec, env) + "\n\n" + _codegen.encoder_source(spec, env)
