"""Which implementation of the serial framing runs: the C one (csrc/framing.c) or the Python reference.

The compiled one is the optional C extension firmware_protocol._cframing, built by `pip install .` /
`make` with the other cores; framing.py, cobs.py and crc.py are the readable reference and the automatic
fallback. The C takes only good input (good frames to encode, good packets to decode) and hands
anything else to the Python, so every error message and FramingStats counter is the Python's.

UARM_PURE_PYTHON=1 forces the fallback (firmware_protocol.cores); it is read once, at import, as the
simulator's core does: a read of os.environ costs ~1 µs, as much as the C framing of a frame, and the
functions ask at every call. In one process, `running("python")` / `running("compiled")` set the
automatic choice for a while (tests, benchmarks).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from types import ModuleType

from .cores import ENV, forced_python, select

NAME = "firmware_protocol._cframing"
WHAT = "COBS, CRC-16/CCITT-FALSE, frames, stream decoder"
_IMPORT_ERROR: str | None = None

try:
    from . import _cframing as _module
except ImportError as exc:  # not built (no compiler at install time): the Python reference runs
    _module = None
    _IMPORT_ERROR = str(exc)

_FORCED = forced_python()
_auto: ModuleType | None = select(_module, _IMPORT_ERROR, NAME)  # the automatic choice, now
_asked = False  # inside running()


def built() -> bool:
    """firmware_protocol._cframing was compiled and imports."""
    return _module is not None


def module(core: str = "auto") -> ModuleType | None:
    """_cframing for `core` ("auto", "compiled", "python"), or None for the Python reference; "compiled"
    is an error when it is not built."""
    return _auto if core == "auto" else select(_module, _IMPORT_ERROR, NAME, core)


@contextlib.contextmanager
def running(core: str) -> Iterator[None]:
    """The automatic choice is `core` inside: encode_frame(s) and the FrameDecoders made here use it."""
    global _auto, _asked
    saved = _auto, _asked
    _auto, _asked = module(core), True
    try:
        yield
    finally:
        _auto, _asked = saved


def describe() -> str:
    """One line for `rig --version` and meta.yaml's cores: which one the automatic choice runs, and why
    the fallback if it is the fallback."""
    if _auto is not None:
        return f"compiled ({NAME}: {WHAT})"
    if _module is None:
        return f"python ({NAME} not built: {_IMPORT_ERROR})"
    return "python (asked for)" if _asked or not _FORCED else f"python ({ENV} is set)"
