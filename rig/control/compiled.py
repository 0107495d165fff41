"""The controller with its per-cycle arithmetic in C (rig._ckernel.Law); law.Controller is the reference.

The wrapper reads every number the law uses from a Controller built by the factory (gains, the nominal
model's constants, the approximator, the adaptive law's rates and ball), so the two cannot be configured
apart; the reference's own checks raise the one ControlError (or ConstraintError) message for bad input.
"""

from __future__ import annotations

import sys
from types import ModuleType

import numpy as np

from .approximators import FuzzyApproximator, NeuralApproximator
from .law import ControlError, Controller, ControlOutput

_KIND = {None: 0, "neural": 1, "fuzzy": 2}  # law.c's APPROX_NONE, APPROX_NEURAL, APPROX_FUZZY


def kernel_parameters(ctrl: Controller) -> dict[str, object]:
    """The constants of eqs. (7)-(14) as `ctrl` and its parts declare them (c_params), by law.c's names."""
    ref, approx, adaptive = ctrl.reference, ctrl.approximator, ctrl.adaptive
    if approx is not None and not isinstance(approx, NeuralApproximator | FuzzyApproximator):
        raise ValueError(f"the compiled kernel has no approximator {approx.name!r}")
    return {
        "q1_start": ref.q1_start, "q1_end": ref.q1_end, "duration": ref.duration,
        # the defaults law.c reads where a part is absent (NOM: no approximator, no adaptive law)
        "input_weights": (0.0,) * 5, "position_universe": 1.0, "velocity_universe": 1.0,
        "inv_rate": (1.0,) * ctrl.n, "m_theta": 1.0, "m_sq": 1.0, "m_sq_in": 1.0,
        **ctrl.c_params(),
        "kind": float(_KIND[approx.name if approx is not None else None]),
        "n_features": float(approx.n_features if approx is not None else 0),
        **(approx.c_params() if approx is not None else {}),
        **(adaptive.c_params() if adaptive is not None else {}),
        "compensated_sum": float(sys.version_info >= (3, 12)),  # how sum() adds floats (eq. (13)'s Θᵀg)
    }


class CompiledController:
    """The interface of Controller: update(t, q, dq, wrench, dt) -> ControlOutput, reset(), and its parts."""

    core = "compiled"

    def __init__(self, reference: Controller, ckernel: ModuleType) -> None:
        self.reference_impl = reference
        self.name = reference.name
        self.n = reference.n
        self.gains = reference.gains
        self.reference = reference.reference
        self.constraint = reference.constraint
        self.approximator = reference.approximator
        self.include_nominal = reference.include_nominal
        self.lambda_d = reference.lambda_d
        zeros = np.zeros(self.n)
        zeros.flags.writeable = False  # NOM's ΞΘ, shared by every output as the reference's is
        self._k = ckernel.Law(kernel_parameters(reference), reference.check_inputs,
                              reference.constraint.sigma_terms, self._torque_fail, ControlOutput, zeros)
        # The kernel's methods themselves: no Python frame per cycle. update_values: update's numbers as
        # law.VALUES' flat floats, no arrays (the loop's form; the one computation, packaged otherwise).
        self.update = self._k.update
        self.update_values = self._k.update_values
        self.reset = self._k.reset

    @property
    def theta(self) -> np.ndarray:
        """A copy of Θ (n, p) (zeros (n, 0) for NOM)."""
        return self._k.theta

    @property
    def theta_norm(self) -> float:
        return self._k.theta_norm

    @property
    def force_integral(self) -> tuple[float, float]:
        """∫(λ − λd) dt of eq. (11), per multiplier."""
        return self._k.force_integral

    def _torque_fail(self, t: float, tau: tuple[float, float, float], x2: float) -> None:
        raise ControlError(f"{self.name} at t = {t} s: non-finite torque {list(tau)} (x2 = {x2})")
