"""The host kernel (velocity estimator + controller): which one ran, and the rule's constants its C reads.

The choice itself is firmware_protocol.cores' (component "host", extension rig._ckernel); the factories
`make_estimator` and `make_controller` ask it once each, and each object they build says in `core` which
implementation it is. Only Savitzky-Golay, the observer on the rule's eq. (6) and the five controllers have
a compiled kernel; any other estimator is the Python reference whatever the choice, and `ran` says so.
"""

from __future__ import annotations

from types import ModuleType
from typing import TYPE_CHECKING

from firmware_protocol import cores

if TYPE_CHECKING:
    from rig.model.rule import RuleDynamics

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


def rule_parameters(dynamics: RuleDynamics) -> dict[str, float | tuple[float, ...]]:
    """The constants of eq. (6) on the rule as `dynamics` and its constraint hold them, by rule.c's names:
    one packing for every compiled part that evaluates the rule (the law and the observer)."""
    import math

    from rig.model.constraint import MIN_COS_U

    con, dyn = dynamics.constraint, dynamics
    k = math.sqrt(1.0 + con.beta * con.beta)  # as RuleDynamics' terms: θ = ψ + u by rotating u by ψ
    return {
        "l1": con.l1, "l2": con.l2, "l3": con.l3, "beta": con.beta, "k": con._k, "psi": con._psi,
        "b_wrist": con._b_wrist, "c": con.c, "branch": float(con.branch), "min_cos_u": MIN_COS_U,
        "cpsi": 1.0 / k, "spsi": con.beta / k,
        "h11": dyn._h11, "h22": dyn._h22, "w12": dyn._w12, "w13": dyn._w13, "w23": dyn._w23,
        "cc": dyn._cc, "sc": dyn._sc, "gravity": float(dyn._gravity), "gx": dyn._gx, "gy": dyn._gy,
        "masses_moments": dyn._m, "g3": dyn._g3, "jc3": dyn._jc3,
    }
