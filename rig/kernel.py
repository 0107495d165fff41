"""Which implementation of the host's per-cycle kernel (velocity estimator + controller) runs.

The compiled one is the optional C extension rig._ckernel (rig/csrc/), built by `pip install .` / `make`
when a C compiler is there; the Python classes of rig.estimation and rig.control are the readable
reference and the automatic fallback. `make_estimator` and `make_controller` pick the compiled one when
it is built and supports the configuration; UARM_PURE_PYTHON=1 in the environment forces the fallback
(the simulator's compiled core reads the same variable). The rule itself, for every core, is
firmware_protocol.cores' (select, description, forced_python); it is re-exported here.

    CORE        "compiled" or "python": what this process's automatic choice is (at import)
    describe()  one line for `rig --version` and meta.yaml
"""

from __future__ import annotations

from types import ModuleType
from typing import TYPE_CHECKING

from firmware_protocol.cores import ENV, description, forced_python, select

if TYPE_CHECKING:
    from rig.model.rule import RuleDynamics

# ENV, description, forced_python and select live in firmware_protocol.cores and are re-exported
__all__ = ["CORE", "ENV", "built", "core", "describe", "description", "forced_python", "module",
           "rule_parameters", "select"]

_IMPORT_ERROR: str | None = None

try:
    from rig import _ckernel as _module
except ImportError as exc:  # not built (no compiler at install time): the Python reference runs
    _module = None
    _IMPORT_ERROR = str(exc)


def built() -> bool:
    """rig._ckernel was compiled and imports."""
    return _module is not None


def module(core: str = "auto") -> ModuleType | None:
    """rig._ckernel for `core`, or None for the Python reference (see select)."""
    return select(_module, _IMPORT_ERROR, "rig._ckernel", core)


def core() -> str:
    """'compiled' or 'python': the automatic choice now (the environment is read at each call)."""
    return "compiled" if module() is not None else "python"


def describe() -> str:
    """One line: which kernel the automatic choice runs, and why the fallback if it is the fallback."""
    return description(_module, _IMPORT_ERROR, "rig._ckernel",
                       "estimators observer savgol, controllers nom nn1 nn2 fs1 fs2")


CORE: str = core()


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
