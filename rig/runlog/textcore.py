"""Which implementation writes the run folder's text (samples.csv's rows, bus.log's lines).

The compiled one is the optional C extension rig._ctext (rig/csrc/text.c), built by `pip install .` /
`make` with the other cores; the Python code in rig.runlog.export and rig.experiment.trace is the readable
reference and the automatic fallback. Both write the same bytes (tests/runlog/test_text_core.py).
UARM_PURE_PYTHON=1 forces the fallback, as for the kernel and the simulator.
"""

from __future__ import annotations

from types import ModuleType

from rig.kernel import description, select

_IMPORT_ERROR: str | None = None

try:
    from rig import _ctext as _module
except ImportError as exc:  # not built (no compiler at install time): the Python reference runs
    _module = None
    _IMPORT_ERROR = str(exc)


def module(core: str = "auto") -> ModuleType | None:
    """rig._ctext for `core` ("auto", "compiled", "python"), or None for the Python reference; "compiled"
    is an error when it is not built."""
    return select(_module, _IMPORT_ERROR, "rig._ctext", core)


def describe() -> str:
    """One line for `rig --version` and meta.yaml's cores: which one the automatic choice runs."""
    return description(_module, _IMPORT_ERROR, "rig._ctext", "samples.csv rows, bus.log lines, record rows")
