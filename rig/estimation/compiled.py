"""SavitzkyGolay and ModelObserver with their per-sample arithmetic in C (rig._ckernel.Savgol, .Observer);
the Python classes are the reference.

Each wrapper takes everything from the reference built by the factory: its parameters, its nominal
weights or gains, polyfit.fit_weights for Savitzky-Golay windows off the grid (a late or missed cycle;
rare), and its checks, which raise the one EstimationError message for a bad sample.
"""

from __future__ import annotations

from types import ModuleType

import numpy as np

from rig.model.constraint import LineConstraint
from rig.model.rule import RuleDynamics

from .observer import ModelObserver, RuleModel
from .polyfit import SavitzkyGolay, fit_weights


class _CompiledEstimator:
    """What both compiled estimators share: the reference's common parameters, the kernel's own reset and
    update (no Python frame per sample), and its state read back."""

    core = "compiled"

    def __init__(self, reference: SavitzkyGolay | ModelObserver) -> None:
        self.reference = reference
        self.n = reference.n
        self.period = reference.period
        self.rest_window = reference.rest_window
        self.rest_tolerance = reference.rest_tolerance
        self.max_gap = reference.max_gap
        self.provides_acceleration = reference.provides_acceleration

    def _bind(self, k: object) -> None:
        self._k = k
        self.reset = k.reset
        self.update = k.update
        self.update_values = k.update_values  # update's numbers as a tuple of floats, no array

    @property
    def velocity(self) -> np.ndarray:
        return self._k.velocity

    @property
    def acceleration(self) -> np.ndarray | None:
        return self._k.acceleration

    @property
    def t(self) -> float | None:
        return self._k.t


class CompiledSavitzkyGolay(_CompiledEstimator):
    """The interface of SavitzkyGolay (reset, update, velocity, acceleration, t and its parameters)."""

    def __init__(self, reference: SavitzkyGolay, ckernel: ModuleType) -> None:
        super().__init__(reference)
        self.window = reference.window
        self.polyorder = reference.polyorder
        c = reference.c_params()
        self._bind(ckernel.Savgol(
            self.n, self.window, self.polyorder, self.period, self.max_gap, self.rest_window,
            c["window_eps"], self.rest_tolerance, c["grid"], c["v_row"], c["a_row"],
            self._fit, reference.reset, self._reject_update,
        ))

    def _fit(self, times: tuple[float, ...], t: float) -> tuple[np.ndarray, np.ndarray | None]:
        """This step's rows off the grid, as SavitzkyGolay._step computes them."""
        w = fit_weights((np.array(times) - t) / self.period, self.polyorder)
        v_row = w[1] / self.period
        a_row = 2.0 * w[2] / self.period**2 if self.polyorder >= 2 else None
        return v_row, a_row

    def _reject_update(self, q: np.ndarray, t: float) -> None:
        """The reference's update at the kernel's last time: it raises the error for this sample."""
        self.reference.t = self._k.t
        self.reference.update(q, t)


# It is a Savitzky-Golay estimator (and so an Estimator): isinstance says so.
SavitzkyGolay.register(CompiledSavitzkyGolay)


def compiles(observer: ModelObserver) -> bool:
    """The kernel runs `observer` as it is: three joints and the rule's eq. (6) itself as the model (a
    RuleModel on a RuleDynamics, not a subclass that could compute something else)."""
    model = observer.model
    return (observer.n == 3 and type(model) is RuleModel and type(model.dynamics) is RuleDynamics
            and type(model.dynamics.constraint) is LineConstraint)


class CompiledModelObserver(_CompiledEstimator):
    """The interface of ModelObserver (reset, update with the held torque, velocity, acceleration, t and its
    parameters), its arithmetic in rig._ckernel.Observer.

    Everything comes from a ModelObserver built by the factory: the rule's constants from its model, the
    nominal gains, the rest parameters, and its checks, which raise the one EstimationError (or the
    constraint's ConstraintError) message for a bad sample.
    """

    uses_torque = True  # the loop passes the torque held since the last sample

    def __init__(self, reference: ModelObserver, ckernel: ModuleType) -> None:
        if not compiles(reference):
            raise ValueError("the compiled observer runs the rule's eq. (6) on 3 joints only")
        super().__init__(reference)
        self.bandwidth_hz = reference.bandwidth_hz
        self.model = reference.model
        dyn = reference.model.dynamics
        c = reference.c_params()
        self._bind(ckernel.Observer(
            dyn.c_params(), self.period, self.bandwidth_hz, c["nominal_gains"], self.max_gap,
            self.rest_window, c["window_eps"], self.rest_tolerance, dyn.constraint.sigma_terms,
            reference.reset, self._reject_update,
        ))

    def _reject_update(self, q: np.ndarray, t: float, tau: np.ndarray | None, t_last: float | None) -> None:
        """The reference's update at the kernel's last time: it raises the error for this sample."""
        self.reference.t = t_last
        self.reference.update(q, t, tau)


# It is a model observer (and so an Estimator): isinstance says so.
ModelObserver.register(CompiledModelObserver)
