"""Straight-line encode/decode functions generated from a MessageSpec, compiled once at import.

Why generate code: cantools walks generic signal lists on every call; a function
written for one layout is one `struct` call and a few operations. The payload is cut into chunks:
- aligned: a byte-aligned 8/16/32/64-bit signal, one struct item of its own signedness (struct also
  range-checks it when the DBC range is the whole raw range);
- table: one byte holding only sub-byte signals (flags, counters, small enums): decoded by indexing a
  256-entry table of ready field tuples, encoded by looking the field tuple up in a dict of valid
  combinations (the lookup is the range check);
- group: any other run of bytes, read as unsigned pieces and taken apart with shifts and masks;
- reserved: bytes no signal touches.
Constants are `repr` literals (exact for floats) and the arithmetic is cantools' own
(raw = round((value - offset) / scale), value = raw * scale + offset), so results agree bit for bit.
Errors take a slow path (_explain.py) that names the frame and the field.
"""

from __future__ import annotations

import itertools
import struct
from dataclasses import dataclass

from .catalogue import MessageSpec, SignalSpec

_ALIGNED = {8: "bB", 16: "hH", 32: "iI", 64: "qQ"}  # bits -> (signed, unsigned) struct codes
_PIECES = {1: "B", 2: "H", 4: "I", 8: "Q"}
MAX_ENCODE_TABLE = 4096  # combinations of a table byte's fields kept in its encode dict
CATCH = (TypeError, ValueError, OverflowError, KeyError, struct.error)


@dataclass(frozen=True)
class Chunk:
    kind: str  # "aligned" | "table" | "group" | "reserved"
    offset: int  # first byte
    size: int  # bytes
    codes: str  # struct codes of its pieces, low bytes first
    members: tuple[SignalSpec, ...]


def _pieces(size: int, signed_top: bool) -> str:
    """Struct pieces of a `size`-byte group, low bytes first: 3 -> 'HB' ('Hb' if the top is signed)."""
    out, left = [], size
    for width in (8, 4, 2, 1):
        while left >= width:
            out.append(_PIECES[width])
            left -= width
    if signed_top:  # a signed signal filling the group: the top piece carries its sign
        out[-1] = out[-1].lower()
    return "".join(out)


def layout(spec: MessageSpec) -> list[Chunk]:
    def span(s: SignalSpec) -> range:
        return range(s.start // 8, (s.start + s.length - 1) // 8 + 1)

    touch: list[list[SignalSpec]] = [[] for _ in range(spec.length)]
    for s in spec.signals:
        for b in span(s):
            touch[b].append(s)
    aligned = {s.start // 8: s for s in spec.signals if s.start % 8 == 0 and s.length in _ALIGNED}

    def kind(b: int) -> str:
        if b in aligned:
            return "aligned"
        if not touch[b]:
            return "reserved"
        return "table" if all(len(span(s)) == 1 for s in touch[b]) else "group"

    chunks: list[Chunk] = []
    i = 0
    while i < spec.length:
        k = kind(i)
        if k == "aligned":
            s = aligned[i]
            chunks.append(Chunk(k, i, s.length // 8, _ALIGNED[s.length][0 if s.signed else 1], (s,)))
            i += s.length // 8
            continue
        if k == "table":
            chunks.append(Chunk(k, i, 1, "B", tuple(touch[i])))
            i += 1
            continue
        j = i
        while j < spec.length and kind(j) == k:
            j += 1
        members = tuple(s for s in spec.signals if i <= s.start // 8 < j)
        whole = len(members) == 1 and members[0].start == 8 * i and members[0].length == 8 * (j - i)
        codes = "x" * (j - i) if k == "reserved" else _pieces(j - i, whole and members[0].signed)
        chunks.append(Chunk(k, i, j - i, codes, members))
        i = j
    return chunks


def _piece_offsets(codes: str) -> list[int]:
    offs, bit = [], 0
    for c in codes:
        offs.append(bit)
        bit += 8 * struct.calcsize("<" + c)
    return offs


def _convert(s: SignalSpec, raw, members: dict):
    """A raw value (sign-correct) as the field's Python value, computed exactly as the generated code does."""
    if s.kind == "bool":
        return bool(raw)
    if s.kind == "enum":
        return members[s.name][raw]  # KeyError: not in the VAL_ table
    if s.kind == "float":
        return raw * s.scale + s.offset if s.offset else raw * s.scale
    return raw


def _field_raw(s: SignalSpec, base_bit: int, total_bits: int, var: str) -> str:
    shift = s.start - base_bit
    raw = f"({var} >> {shift})" if shift else var
    if shift + s.length < total_bits:
        raw = f"({raw} & {(1 << s.length) - 1:#x})"
    if s.signed:
        sign = 1 << (s.length - 1)
        raw = f"(({raw} ^ {sign:#x}) - {sign:#x})"
    return raw


def _decoded(s: SignalSpec, raw: str, env: dict) -> str:
    if s.kind == "bool":
        return f"_BOOL[{raw}]"
    if s.kind == "enum":
        env[f"_E_{s.name}"] = env["_members"][s.name]
        return f"_E_{s.name}[{raw}]"
    if s.kind == "float":
        return f"{raw} * {s.scale!r}" + (f" + {s.offset!r}" if s.offset else "")
    return raw


def _decode_table(s_list: tuple[SignalSpec, ...], base_bit: int, members: dict) -> tuple:
    table = []
    for byte in range(256):
        try:
            entry = []
            for s in s_list:
                raw = (byte >> (s.start - base_bit)) & ((1 << s.length) - 1)
                if s.signed and raw >> (s.length - 1):
                    raw -= 1 << s.length
                entry.append(_convert(s, raw, members))
            table.append(tuple(entry))
        except KeyError:
            table.append(None)  # concatenating None raises TypeError: the slow path names the field
    return tuple(table)


def decoder_source(spec: MessageSpec, env: dict) -> str:
    chunks = layout(spec)
    env["_unpack"] = struct.Struct("<" + "".join(c.codes for c in chunks)).unpack
    names, lines = [], []
    segments: list[list[str] | str] = [["_node"]] if spec.node_addressed else []

    def scalar(expr: str) -> None:
        if segments and isinstance(segments[-1], list):
            segments[-1].append(expr)
        else:
            segments.append([expr])

    for k, c in enumerate(chunks):
        var = f"_c{k}"
        if c.kind == "reserved":
            continue
        if len(c.codes) == 1:
            names.append(var)
        else:  # an odd-sized group comes in pieces: put it back together
            pieces = [f"{var}_{p}" for p in range(len(c.codes))]
            names.extend(pieces)
            lines.append(f"    {var} = " + " | ".join(
                f"({v} << {o})" if o else v for v, o in zip(pieces, _piece_offsets(c.codes), strict=True)))
        if c.kind == "table" and len(c.members) > 1:
            env[f"_T{k}"] = _decode_table(c.members, 8 * c.offset, env["_members"])
            segments.append(f"_T{k}[{var}]")
            continue
        whole = c.kind == "aligned" or (len(c.members) == 1 and c.members[0].length == 8 * c.size)
        for s in c.members:
            raw = var if whole else _field_raw(s, 8 * c.offset, 8 * c.size, var)
            scalar(_decoded(s, raw, env))
    parts = [f"({', '.join(seg)},)" if isinstance(seg, list) else seg for seg in segments]
    target = ", ".join(names) + ("," if len(names) == 1 else "")
    body = [
        "def _make(_node):",
        "  def _decode(data):",
        "    try:",
        f"      {target} = _unpack(data)",
        "    except (_StructError, TypeError):",
        "      raise _length_error(_node, data) from None",
        *lines,
        "    try:",
        f"      return _new(_cls, {' + '.join(parts) or '()'})",
        "    except (KeyError, TypeError):",
        "      raise _choice_error(_node, data) from None",
        "  return _decode",
    ]
    return "\n".join(body)


def _full_range(s: SignalSpec) -> bool:
    return s.kind != "float" and s.minimum == s.raw_min and s.maximum == s.raw_max


def float_bounds(s: SignalSpec) -> tuple[float, float]:
    """The values a float signal's encoder takes: the DBC's min/max widened by cantools' strict
    tolerance, |scale| * 1e-6 (rig._chal's TORQUE_CMD encode tests the same two numbers)."""
    return s.minimum - abs(s.scale) * 1e-6, s.maximum + abs(s.scale) * 1e-6


def _check(s: SignalSpec, var: str, env: dict) -> str:
    """The inline test that `var` may go on the wire (the slow path says why when it may not)."""
    if s.kind == "float":
        lo, hi = float_bounds(s)
        return f"{lo!r} <= {var} <= {hi!r}"
    if s.kind == "enum" and set(s.choices) != set(range(min(s.choices), max(s.choices) + 1)):
        env[f"_CH_{s.name}"] = frozenset(s.choices)
        return f"{var} in _CH_{s.name}"
    lo, hi = (min(s.choices), max(s.choices)) if s.kind == "enum" else (s.minimum, s.maximum)
    if not s.signed and lo == 0 and hi == s.raw_max:
        return f"not {var} >> {s.length}"
    return f"{lo} <= {var} <= {hi}"


def _raw(s: SignalSpec, var: str) -> str:
    if s.kind == "float":
        num = f"({var} - {s.offset!r})" if s.offset else var
        return f"_round({num} / {s.scale!r})"
    return var


def _encode_table(c: Chunk) -> dict | None:
    """Valid field tuples of a table byte -> the byte; None when a float or too many combinations."""
    if any(s.kind == "float" for s in c.members):
        return None
    ranges = [sorted(s.choices) if s.kind == "enum" else range(s.minimum, s.maximum + 1) for s in c.members]
    if _product_size(ranges) > MAX_ENCODE_TABLE:
        return None
    table = {}
    for values in itertools.product(*ranges):
        byte = 0
        for s, v in zip(c.members, values, strict=True):
            byte |= (v & ((1 << s.length) - 1)) << (s.start - 8 * c.offset)
        table[values] = byte
    return table


def _product_size(ranges) -> int:
    size = 1
    for r in ranges:
        size *= len(r)
    return size


def encoder_source(spec: MessageSpec, env: dict) -> str:
    chunks = layout(spec)
    env["_pack"] = struct.Struct("<" + "".join(c.codes for c in chunks)).pack
    var = {s.name: f"v_{s.name}" for s in spec.signals}
    unpack = (["node"] if spec.node_addressed else []) + list(var.values())
    checks: list[str] = []
    if spec.node_addressed:  # the id table is the node's range check, and gives an int id for 2.0
        env["_FID"] = {n: spec.base_id + n for n in range(spec.node_min, spec.node_max + 1)}
    lines, args = [], []
    for k, c in enumerate(chunks):
        if c.kind == "reserved":
            continue
        if c.kind == "aligned":
            s = c.members[0]
            if not _full_range(s):  # struct itself rejects what does not fit the full raw range
                checks.append(_check(s, var[s.name], env))
            args.append(_raw(s, var[s.name]))
            continue
        if c.kind == "table" and len(c.members) > 1:
            table = _encode_table(c)
            if table is not None:
                env[f"_ET{k}"] = table
                key = ", ".join(var[s.name] for s in c.members) + ("," if len(c.members) == 1 else "")
                args.append(f"_ET{k}[({key})]")  # KeyError for a value outside its range
                continue
        whole = len(c.members) == 1 and c.members[0].length == 8 * c.size
        terms = []
        for s in c.members:
            raw = _raw(s, var[s.name])
            if not (whole and _full_range(s)):  # else the struct pieces reject what does not fit
                checks.append(_check(s, var[s.name], env))
            if s.signed and not whole:
                raw = f"({raw} & {(1 << s.length) - 1:#x})"
            shift = s.start - 8 * c.offset
            terms.append(f"({raw} << {shift})" if shift else raw)
        expr = " | ".join(terms)
        if len(c.codes) == 1:
            args.append(expr)
            continue
        group = expr if expr.isidentifier() else f"_g{k}"
        if group != expr:
            lines.append(f"      {group} = {expr}")
        for p, (code, off) in enumerate(zip(c.codes, _piece_offsets(c.codes), strict=True)):
            piece = f"({group} >> {off})" if off else group
            top = p == len(c.codes) - 1
            mask = (1 << (8 * struct.calcsize("<" + code))) - 1
            args.append(piece if top else f"({piece} & {mask:#x})")
    fid = "_FID[node]" if spec.node_addressed else str(spec.base_id)
    target = ", ".join(unpack) + ("," if len(unpack) == 1 else "")
    ret = [*lines, f"      return {fid}, _pack({', '.join(args)})"]
    if not checks:
        ret = [line[2:] for line in ret]
    body = [
        "def _encode(m):",
        "  try:",
        f"    {target} = m",
        *([f"    if {' and '.join(checks)}:"] if checks else []),
        *ret,
        "  except _CATCH:",
        "    pass",
        "  return _slow_encode(m)",
    ]
    return "\n".join(body)
