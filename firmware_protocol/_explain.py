"""The slow paths of the generated codec: run only when a frame or a value is bad, to say exactly what.

The generated code checks everything inline and, on any failure, hands the whole message (or payload)
here; these functions look at it field by field and build the error that names frame, node, id, field.
Integer fields take ints, bools, numpy integers and integral floats (3.0); anything else is refused.
"""

from __future__ import annotations

import math
import numbers
import operator
from collections.abc import Callable

from .catalogue import MessageSpec, SignalSpec
from .errors import FrameLengthError, SignalValueError, frame_label


def _as_int(value: object) -> int | None:
    """An integer field's value as int: ints, bools, numpy integers, and integral floats (3.0); else None."""
    try:
        return operator.index(value)
    except TypeError:
        pass
    if isinstance(value, numbers.Real) and math.isfinite(value) and float(value).is_integer():
        return int(value)
    return None


def _problem(s: SignalSpec, value: object) -> str | None:
    if s.kind == "float":
        if not isinstance(value, numbers.Real):
            return f"expected a number, got {value!r} ({type(value).__name__})"
        lo, hi = s.minimum - abs(s.scale) * 1e-6, s.maximum + abs(s.scale) * 1e-6
        if not lo <= float(value) <= hi:
            return f"{value!r} outside [{s.minimum}, {s.maximum}] {s.unit}".rstrip()
        return None
    ivalue = _as_int(value)
    if ivalue is None:
        return f"expected an integer, got {value!r} ({type(value).__name__})"
    if s.kind == "enum":
        return None if ivalue in s.choices else f"{value!r} is not one of {s.enum} {sorted(s.choices)}"
    if not s.minimum <= ivalue <= s.maximum:
        return f"{value!r} outside [{s.minimum}, {s.maximum}] {s.unit}".rstrip()
    return None


def make_slow_encode(spec: MessageSpec, env: dict) -> Callable[[tuple], tuple[int, bytes]]:
    """What the generated encoder calls when its inline checks fail: raise the error naming the field,
    or, if every value is acceptable once integral floats are made ints, encode that message."""

    def _slow_encode(m: tuple) -> tuple[int, bytes]:
        values = dict(zip(spec.field_names, m, strict=True))
        node = _as_int(values["node"]) if spec.node_addressed else None
        if spec.node_addressed:
            shown = values["node"]
            label = frame_label(spec.name, spec.base_id + node if node is not None else spec.base_id, shown)
            if node is None or not spec.node_min <= node <= spec.node_max:
                allowed = f"[{spec.node_min}, {spec.node_max}]"
                raise SignalValueError(f"{label}: field node: {shown!r} outside {allowed}")
        else:
            label = frame_label(spec.name, spec.base_id)
        for s in spec.signals:
            problem = _problem(s, values[s.name])
            if problem:
                raise SignalValueError(f"{label}: field {s.name}: {problem}")
        normal = tuple(v if n != "node" and spec.signal(n).kind == "float" else _as_int(v)
                       for n, v in values.items())
        if all(type(a) is type(b) for a, b in zip(normal, m, strict=True)):
            raise SignalValueError(f"{label}: cannot encode {m!r}")  # nothing to normalise: give up
        return env["_encode"](env["_cls"]._make(normal))

    return _slow_encode


def make_decode_errors(spec: MessageSpec):
    def label(node: int) -> str:
        return frame_label(spec.name, spec.base_id + node, node if spec.node_addressed else None)

    def _length_error(node: int, data: object) -> FrameLengthError:
        try:
            got = f"{len(bytes(data))} bytes"
        except TypeError:
            got = f"a {type(data).__name__}, not bytes"
        return FrameLengthError(f"{label(node)}: payload of {got}, expected {spec.length}")

    def _choice_error(node: int, data: bytes) -> SignalValueError:
        word = int.from_bytes(bytes(data), "little")
        for s in spec.signals:
            raw = (word >> s.start) & ((1 << s.length) - 1)
            if s.kind == "enum" and raw not in s.choices:
                what = f"field {s.name}: raw value {raw} is not one of {s.enum} {sorted(s.choices)}"
                return SignalValueError(f"{label(node)}: {what}")
        return SignalValueError(f"{label(node)}: cannot decode {bytes(data).hex()}")

    return _length_error, _choice_error
