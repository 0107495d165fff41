"""Consistent Overhead Byte Stuffing: a packet with no zero byte, so 0x00 can delimit frames.

Overhead is one byte per 254 (one byte for any CAN-sized frame), and a receiver that starts anywhere
in the stream resynchronises at the next 0x00.
"""

from __future__ import annotations

from .errors import FramingError

_CODES = [bytes((n + 1,)) for n in range(254)]  # the code byte of a group of n data bytes


def encode(data: bytes) -> bytes:
    """COBS-encode `data` (no delimiter added)."""
    segments = bytes(data).split(b"\x00")
    if len(data) < 254:  # every group is shorter than a full block: its code is its length + 1
        return b"".join([_CODES[len(seg)] + seg for seg in segments])
    out = bytearray()
    last = len(segments) - 1
    for i, seg in enumerate(segments):
        full_blocks = False
        while len(seg) >= 254:
            out.append(0xFF)
            out += seg[:254]
            seg = seg[254:]
            full_blocks = True
        if seg or not full_blocks or i != last:  # a trailing empty group after a full block is implied
            out.append(len(seg) + 1)
            out += seg
    return bytes(out)


def decode(packet: bytes) -> bytes:
    """The data of one COBS packet (delimiters removed); FramingError if it is not valid COBS."""
    out = bytearray()
    i, n = 0, len(packet)
    while i < n:
        code = packet[i]
        if code == 0:
            raise FramingError(f"COBS: zero byte at offset {i} inside a packet")
        end = i + code
        if end > n:
            left = n - i - 1
            raise FramingError(f"COBS: group at offset {i} needs {code - 1} bytes, {left} left (truncated)")
        group = packet[i + 1 : end]
        if 0 in group:
            raise FramingError(f"COBS: zero byte inside the group at offset {i}")
        out += group
        i = end
        if code != 0xFF and i < n:
            out.append(0)
    return bytes(out)
