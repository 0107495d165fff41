"""The host kernel (velocity estimator + controller): which implementation runs, and which one a run ran.

The choice itself is firmware_protocol.cores' (component "host", extension rig._ckernel); the factories
`make_estimator` and `make_controller` ask it once each, and each object they build says in `core` which
implementation it is. Only Savitzky-Golay, the observer on the rule's eq. (6) and the five controllers have
a compiled kernel; any other estimator is the Python reference whatever the choice, and `ran` says so.
The C reads the rule's constants from RuleDynamics.c_params() (rig.model), by name.
"""

from __future__ import annotations

from types import ModuleType

from firmware_protocol import cores

NAME = "host"


def module(core: str = "auto") -> ModuleType | None:
    """rig._ckernel for `core` ("auto", "compiled", "python"), or None for the Python reference."""
    return cores.choose(NAME, core, ValueError)


def ran(estimator: object, controller: object) -> str:
    """meta.yaml's host line for the estimator and the controller a run built (their own `core`)."""
    est, ctrl = getattr(estimator, "core", "python"), getattr(controller, "core", "python")
    if est == ctrl:
        return cores.ran(NAME, est)
    if est == "compiled":
        return f"compiled estimator, python controller ({type(controller).__name__})"
    why = ("the compiled observer models the rule's eq. (6) on 3 joints only"
           if type(estimator).__name__ == "ModelObserver" else "rig._ckernel has savgol and observer only")
    return f"compiled controller, python estimator ({type(estimator).__name__}: {why})"
