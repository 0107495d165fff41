"""Which implementation of the serial framing runs: the C one (csrc/framing.c) or the Python reference.

The compiled one is the optional C extension firmware_protocol._cframing, built by `pip install .` /
`make` with the other cores; framing.py, cobs.py and crc.py are the readable reference and the automatic
fallback. The C takes only good input (good frames to encode, good packets to decode) and hands
anything else to the Python, so every error message and FramingStats counter is the Python's.
UARM_PURE_PYTHON=1 forces the fallback (firmware_protocol.cores).
"""

from __future__ import annotations

from types import ModuleType

from .cores import description, select

NAME = "firmware_protocol._cframing"
_IMPORT_ERROR: str | None = None

try:
    from . import _cframing as _module
except ImportError as exc:  # not built (no compiler at install time): the Python reference runs
    _module = None
    _IMPORT_ERROR = str(exc)


def built() -> bool:
    """firmware_protocol._cframing was compiled and imports."""
    return _module is not None


def module(core: str = "auto") -> ModuleType | None:
    """_cframing for `core` ("auto", "compiled", "python"), or None for the Python reference; "compiled"
    is an error when it is not built. The environment is read at each call."""
    return select(_module, _IMPORT_ERROR, NAME, core)


def describe() -> str:
    """One line for `rig --version` and meta.yaml's cores: which one the automatic choice runs."""
    return description(_module, _IMPORT_ERROR, NAME, "COBS, CRC-16/CCITT-FALSE, frames, stream decoder")
