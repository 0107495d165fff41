"""CRC-16/CCITT-FALSE, table-driven: poly 0x1021, init 0xFFFF, no reflection, no final xor.

Chosen for the serial link because every microcontroller SDK has it (often in hardware) and its check
value is well known: crc16(b"123456789") == 0x29B1. It detects every burst of up to 16 bits.
"""

from __future__ import annotations

POLY = 0x1021
INIT = 0xFFFF
CHECK = 0x29B1  # crc16(b"123456789")


def _table() -> tuple[int, ...]:
    rows = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ POLY) if crc & 0x8000 else crc << 1
        rows.append(crc & 0xFFFF)
    return tuple(rows)


_TABLE = _table()


def crc16(data: bytes, crc: int = INIT) -> int:
    """CRC-16/CCITT-FALSE of `data`; pass a previous result as `crc` to continue over several pieces."""
    table = _TABLE
    for b in data:
        crc = ((crc << 8) & 0xFFFF) ^ table[(crc >> 8) ^ b]
    return crc
