"""The registry of the optional compiled cores: every component, the one rule that picks its implementation.

Each component below has a Python reference (the readable one, and the automatic fallback) and an optional
C extension built by `pip install .` / `make` when a C compiler is there. The table names the extensions of
all three packages, by name only: an extension is imported the first time the layer that owns it asks, so
this module, at the bottom of firmware_protocol <- rig <- sim_backend, imports nothing of the others.

The rule, the same for every component:
- "auto" runs the compiled core unless it is not built or UARM_PURE_PYTHON (anything but '' or '0') forces
  the fallback; the variable is read once, at import;
- "compiled" asks for it explicitly and is an error when it is not built; "python" asks for the reference;
- `forcing(core, *names)` is the one override, for tests and benches: inside it, "auto" means `core`.
A component may still run the reference for a configuration its C does not model; the object it builds
then says so in its own `core` ("python (why)"), and the run records that (`ran`).
"""

from __future__ import annotations

import contextlib
import importlib
import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from types import ModuleType

ENV = "UARM_PURE_PYTHON"
CHOICES = ("auto", "compiled", "python")


@dataclass(frozen=True)
class Component:
    name: str  # the key in meta.yaml's cores
    extension: str  # the C extension's dotted name
    label: str  # what the component is, for `rig --version`
    what: str  # what its C runs


COMPONENTS: dict[str, Component] = {c.name: c for c in (
    Component("host", "rig._ckernel", "host kernel (estimator, controller)",
              "estimators observer savgol, controllers nom nn1 nn2 fs1 fs2"),
    Component("hal", "rig._chal", "HAL data path (state frames, encoders, DAQ)",
              "state frames, encoders, DAQ conversion, TORQUE_CMD, python-can messages"),
    Component("text", "rig._ctext", "run folder text (samples.csv, bus.log)",
              "samples.csv rows, bus.log lines, record rows"),
    Component("safety", "rig._csafety", "safety supervisor's screen",
              "clears the all-clear cycle; every trip from the Python checks"),
    Component("framing", "firmware_protocol._cframing", "serial framing (COBS, CRC-16)",
              "COBS, CRC-16/CCITT-FALSE, frames, stream decoder"),
    Component("sim", "sim_backend._csim", "simulated rig (nodes, plant)",
              "C nodes, plant and SYNC cycle"),
)}

FORCED = os.environ.get(ENV, "") not in ("", "0")  # read once: some ask at every frame
_loaded: dict[str, tuple[ModuleType | None, str | None]] = {}  # name -> (extension or None, import error)
_forced: dict[str, str] = {}  # name -> "compiled" / "python" inside forcing()


def _component(name: str) -> Component:
    try:
        return COMPONENTS[name]
    except KeyError:
        raise ValueError(f"no compiled component {name!r}; expected one of {', '.join(COMPONENTS)}") from None


def _load(name: str) -> tuple[ModuleType | None, str | None]:
    if name not in _loaded:
        try:
            _loaded[name] = (importlib.import_module(_component(name).extension), None)
        except ImportError as exc:  # not built (no compiler at install time): the Python reference runs
            _loaded[name] = (None, str(exc))
    return _loaded[name]


def built(name: str) -> bool:
    """The component's extension was compiled and imports."""
    return _load(name)[0] is not None


def choose(name: str, core: str = "auto", error: type[Exception] = RuntimeError) -> ModuleType | None:
    """The extension to run component `name` with for `core`, or None for the Python reference."""
    if core not in CHOICES:
        raise ValueError(f"core must be one of {', '.join(CHOICES)}, got {core!r}")
    if core == "auto":
        core = _forced.get(name, "python" if FORCED else "auto")
    if core == "python":
        return None
    module, why = _load(name)
    if core == "compiled" and module is None:
        raise error(f"the compiled core {_component(name).extension} is not built ({why})")
    return module


def automatic(name: str) -> str:
    """One line: what "auto" runs for component `name` now, and why the fallback if it is the fallback."""
    c = _component(name)
    module, why = _load(name)
    if choose(name) is not None:
        return f"compiled ({c.extension}: {c.what})"
    if module is None:
        return f"python ({c.extension} not built: {why})"
    return "python (asked for)" if name in _forced else f"python ({ENV} is set)"


def ran(name: str, core: str | None = None) -> str:
    """What component `name` ran: `core` as the object it built reports it ("compiled", "python" or
    "python (why)"), or the automatic choice when it does not say. A bare "compiled" or "python" gets the
    registry's line for it (which module, or why the fallback)."""
    line = automatic(name)
    if core is None:
        return line
    if core == "compiled":
        return line if line.startswith("compiled") else f"compiled ({_component(name).extension})"
    if core == "python":
        return line if line.startswith("python") else "python (asked for)"
    return core


def report(actual: Mapping[str, str | None] | None = None) -> dict[str, str]:
    """Every component's line (meta.yaml's cores, `rig --version`, the benches): the automatic choice, or
    what the run's own objects ran where `actual` names it."""
    actual = actual or {}
    return {name: ran(name, actual.get(name)) for name in COMPONENTS}


@contextlib.contextmanager
def forcing(core: str, *names: str) -> Iterator[None]:
    """Inside, "auto" means `core` ("python" or "compiled") for the named components (all, if none)."""
    if core not in ("python", "compiled"):
        raise ValueError(f"forcing: core must be 'python' or 'compiled', got {core!r}")
    chosen = names or tuple(COMPONENTS)
    for name in chosen:
        _component(name)
        if core == "compiled":
            choose(name, "compiled")  # an error now, not at the first frame, when it is not built
    saved = dict(_forced)
    _forced.update(dict.fromkeys(chosen, core))
    try:
        yield
    finally:
        _forced.clear()
        _forced.update(saved)
