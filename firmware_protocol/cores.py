"""The one rule every optional compiled core follows: which implementation the automatic choice runs.

Each core (this package's framing, rig's kernel, HAL, text and screen, the simulator) is an optional C
extension built by `pip install .` / `make` when a C compiler is there, beside the Python reference that
is also the automatic fallback. UARM_PURE_PYTHON set to anything but '' or '0' forces the fallback. It
lives here, at the bottom of firmware_protocol <- rig <- sim_backend, so every layer reads the same rule.
"""

from __future__ import annotations

import os
from types import ModuleType

ENV = "UARM_PURE_PYTHON"


def forced_python() -> bool:
    """UARM_PURE_PYTHON set to anything but '' or '0'."""
    return os.environ.get(ENV, "") not in ("", "0")


def select(extension: ModuleType | None, import_error: str | None, name: str, core: str = "auto",
           error: type[Exception] = RuntimeError) -> ModuleType | None:
    """The extension `name` to use for `core` ("auto", "compiled", "python"), or None for the Python
    reference; one rule for every optional core.

    "auto" is the compiled one unless it is not built or UARM_PURE_PYTHON forces the fallback; "compiled"
    asks for it explicitly (tests, benchmarks) and is an `error` when it is not built.
    """
    if core == "python":
        return None
    if core == "compiled":
        if extension is None:
            raise error(f"the compiled core {name} is not built ({import_error})")
        return extension
    if core != "auto":
        raise ValueError(f"core must be 'auto', 'compiled' or 'python', got {core!r}")
    return None if forced_python() else extension


def description(extension: ModuleType | None, import_error: str | None, name: str, what: str) -> str:
    """One line for `rig --version` and meta.yaml's cores: which one the automatic choice runs, and why
    the fallback if it is the fallback."""
    if select(extension, import_error, name) is not None:
        return f"compiled ({name}: {what})"
    if extension is not None:
        return f"python ({ENV} is set)"
    return f"python ({name} not built: {import_error})"
