"""CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final xor.

Chosen for the serial link because every microcontroller SDK has it (often in hardware) and its check
value is well known: crc16(b"123456789") == 0x29B1. It detects every burst of up to 16 bits.
"""

from __future__ import annotations

import binascii

POLY = 0x1021
INIT = 0xFFFF
CHECK = 0x29B1  # crc16(b"123456789")


def crc16(data: bytes, crc: int = INIT) -> int:
    """CRC-16/CCITT-FALSE of `data`; pass a previous result as `crc` to continue over several pieces.

    The standard library's CRC-CCITT (`binascii.crc_hqx`) is this CRC when started at 0xFFFF: the same
    polynomial, no reflection, no final xor; in C, so a frame costs far less than in
    a table-driven Python loop (both ends of a serial line do it for every frame).
    """
    return binascii.crc_hqx(data, crc)
