"""Which implementation of the serial framing runs: the C one (csrc/framing.c) or the Python reference.

The compiled one is the optional C extension firmware_protocol._cframing; framing.py, cobs.py and crc.py
are the readable reference and the automatic fallback. The C takes only good input (good frames to encode,
good packets to decode) and hands anything else to the Python, so every error message and FramingStats
counter is the Python's. firmware_protocol.cores chooses (component "framing"); `cores.forcing` sets the
automatic choice for a while (tests, benchmarks).
"""

from __future__ import annotations

from types import ModuleType

from . import cores


def module(core: str = "auto") -> ModuleType | None:
    """_cframing for `core` ("auto", "compiled", "python"), or None for the Python reference; "compiled"
    is an error when it is not built."""
    return cores.choose("framing", core)
