"""The slow paths of the generated codec: run only when a frame or a value is bad, to say exactly what.

The generated code checks everything inline and, on any failure, hands the whole message (or payload)
here; these functions look at it field by field and build the error that names frame, node, id, field.
"""

from __future__ import annotations

import numbers
import operator
from collections.abc import Callable

from .catalogue import MessageSpec, SignalSpec
from .errors import FrameLengthError, SignalValueError, frame_label


def _value_problem(s: SignalSpec, value: object) -> str | None:
    if s.kind == "float":
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            return f"expected a number, got {value!r} ({type(value).__name__})"
        lo, hi = s.minimum - abs(s.scale) * 1e-6, s.maximum + abs(s.scale) * 1e-6
        if not lo <= float(value) <= hi:
            return f"{value!r} outside [{s.minimum}, {s.maximum}] {s.unit}".rstrip()
        return None
    try:
        ivalue = operator.index(value)
    except TypeError:
        return f"expected an integer, got {value!r} ({type(value).__name__})"
    if s.kind == "enum":
        return None if ivalue in s.choices else f"{value!r} is not one of {s.enum} {sorted(s.choices)}"
    if not s.minimum <= ivalue <= s.maximum:
        return f"{value!r} outside [{s.minimum}, {s.maximum}] {s.unit}".rstrip()
    return None


def make_encode_error(spec: MessageSpec) -> Callable[[tuple], SignalValueError]:
    def _encode_error(m: tuple) -> SignalValueError:
        values = dict(zip(spec.field_names, m, strict=True))
        node = values.get("node") if spec.node_addressed else None
        good_node = isinstance(node, int) and not isinstance(node, bool)
        label = frame_label(spec.name, spec.base_id + node if good_node else spec.base_id, node)
        if spec.node_addressed and not (good_node and spec.node_min <= node <= spec.node_max):
            allowed = f"[{spec.node_min}, {spec.node_max}]"
            return SignalValueError(f"{label}: field node: {node!r} outside {allowed}")
        for s in spec.signals:
            problem = _value_problem(s, values[s.name])
            if problem:
                return SignalValueError(f"{label}: field {s.name}: {problem}")
        return SignalValueError(f"{label}: cannot encode {m!r}")

    return _encode_error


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
