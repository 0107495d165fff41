"""Which implementation writes the run folder's text (samples.csv's rows, bus.log's lines, record rows).

The compiled one is the optional C extension rig._ctext (rig/csrc/text.c); the Python code in
rig.runlog.export and rig.experiment.trace is the readable reference and the automatic fallback. Both write
the same bytes (tests/runlog/test_text_core.py). firmware_protocol.cores chooses (component "text").
"""

from __future__ import annotations

from types import ModuleType

from firmware_protocol import cores


def module(core: str = "auto") -> ModuleType | None:
    """rig._ctext for `core` ("auto", "compiled", "python"), or None for the Python reference; "compiled"
    is an error when it is not built."""
    return cores.choose("text", core)
