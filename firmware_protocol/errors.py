"""Every failure the wire can produce: one family, so callers catch `ProtocolError` and nothing bare.

Messages name the frame (name, node and id in hex) and the field, so a log line says what to fix.
"""

from __future__ import annotations


class ProtocolError(Exception):
    """Base of every expected protocol failure (bad frame, bad value, bad serial data, bad catalogue)."""


class CatalogueError(ProtocolError):
    """The DBC file itself is inconsistent (colliding ids, a range its bits cannot hold, ...)."""


class UnknownMessageError(ProtocolError, LookupError):
    """A message name the catalogue does not define."""


class UnknownFrameError(ProtocolError, LookupError):
    """A frame id that no message of the catalogue (at any node) maps to."""


class FrameLengthError(ProtocolError):
    """A payload whose length differs from the message's length."""


class SignalValueError(ProtocolError, ValueError):
    """A field value that cannot go on the wire: out of range, wrong type, not one of its choices."""


class BudgetError(ProtocolError):
    """A bus budget that cannot be computed (bad numbers, a topology the catalogue cannot serve)."""


class FramingError(ProtocolError):
    """A serial frame that cannot be unwrapped: bad COBS, truncated, too long, malformed header."""


class CrcError(FramingError):
    """A serial frame whose CRC-16 does not match its contents."""


def frame_label(name: str, frame_id: int, node: int | None = None) -> str:
    """'ENC_STATE node 2 (0x182)': the way every error of this package names a frame."""
    where = f" node {node}" if node is not None else ""
    return f"{name}{where} (0x{frame_id:03X})"
