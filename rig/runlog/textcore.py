"""Which implementation writes the run folder's text (samples.csv's rows, bus.log's lines).

The compiled one is the optional C extension rig._ctext (rig/csrc/text.c), built by `pip install .` /
`make` with the other cores; the Python code in rig.runlog.export and rig.experiment.trace is the readable
reference and the automatic fallback. Both write the same bytes (tests/runlog/test_text_core.py).
UARM_PURE_PYTHON=1 forces the fallback, as for the kernel and the simulator.
"""

from __future__ import annotations

from types import ModuleType

from rig.kernel import ENV, forced_python

_IMPORT_ERROR: str | None = None

try:
    from rig import _ctext as _module
except ImportError as exc:  # not built (no compiler at install time): the Python reference runs
    _module = None
    _IMPORT_ERROR = str(exc)


def module(core: str = "auto") -> ModuleType | None:
    """rig._ctext for `core` ("auto", "compiled", "python"), or None for the Python reference; "compiled"
    is an error when it is not built."""
    if core == "python":
        return None
    if core == "compiled":
        if _module is None:
            raise RuntimeError(f"the compiled text core rig._ctext is not built ({_IMPORT_ERROR})")
        return _module
    if core != "auto":
        raise ValueError(f"core must be 'auto', 'compiled' or 'python', got {core!r}")
    return None if forced_python() else _module


def describe() -> str:
    """One line for `rig --version` and meta.yaml's cores: which one the automatic choice runs."""
    if module() is not None:
        return "compiled (rig._ctext: samples.csv rows, bus.log lines)"
    if _module is not None:
        return f"python ({ENV} is set)"
    return f"python (rig._ctext not built: {_IMPORT_ERROR})"
