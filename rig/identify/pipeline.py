"""rig identify's computation: recordings -> derivatives -> weighted least squares -> a consistent arm.

What it identifies is the model that predicts the COMMANDED torque from the motion: a common scale of the
torque constants and of every inertial and friction parameter cannot be told apart (τ_cmd = Y π / g for
any common g), so π is in the drives' command units. With `ratios` the per-joint torque constants relative
to joint 1's are fitted too; without, their differences are model error (docs/identification.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rig.model.dynamics import PlanarArm

from . import signals
from .fit import Fit, weighted_least_squares
from .physical import Consistent, make_consistent
from .recording import IdentifyError, Recording, load
from .regressor import BaseSet


@dataclass(frozen=True)
class Options:
    # periodic records: harmonics kept up to here; None: 5 × the excitation's highest harmonic, room for
    # the torque's nonlinear harmonics but little for the encoder's quantization, which the PD feeds back
    # into τ (noise in τ correlated with the noise in q̈: a bias that grows with the cutoff)
    harmonic_cutoff_hz: float | None = None
    filter_cutoff_hz: float = 15.0  # other records: the zero-phase Butterworth's cutoff
    skip_periods: int = 1  # the first period(s) carry the approach's transient
    ratios: bool = False  # fit joints 2..n's torque constants relative to joint 1's


@dataclass
class Result:
    base: BaseSet
    nominal: PlanarArm
    fit: Fit
    consistent: Consistent
    recordings: list[Recording]
    data: list[signals.Derived]
    options: Options
    nominal_parameters: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.nominal_parameters = self.base.parameters(self.nominal)

    @property
    def gains(self) -> np.ndarray:
        """Each joint's torque constant relative to joint 1's (ones without `ratios`)."""
        n = self.base.n
        if len(self.fit.estimate) == self.base.size:
            return np.ones(n)
        return np.concatenate([[1.0], self.fit.estimate[self.base.size:]])

    def predict(self, d: signals.Derived, consistent: bool = True) -> np.ndarray:
        """The commanded torque (N, n) the identified model predicts for the motion of d."""
        pi = self.consistent.parameters if consistent else self.fit.estimate[: self.base.size]
        return d.regressor(self.base) @ pi / self.gains


def derive(rec: Recording, options: Options) -> signals.Derived:
    """q̇, q̈ of one recording: whole periods averaged when it is an excitation, else filtered."""
    dt = rec.dt
    try:
        if rec.excitation is None:
            return signals.filtered(rec.q, rec.tau, dt, options.filter_cutoff_hz)
        period = rec.excitation.period
        start = rec.t[0] + rec.trajectory_start + options.skip_periods * period
        i0 = int(np.searchsorted(rec.t, start - 0.5 * dt))
        k = int(round(period / dt))
        whole = (rec.t.size - i0) // k
        if whole < 1:
            raise IdentifyError(f"{rec.folder}: too short: no whole period of {period:g} s after the "
                                f"approach and {options.skip_periods} skipped period(s)")
        end = i0 + whole * k
        cutoff = options.harmonic_cutoff_hz or 5.0 * rec.excitation.harmonics / period
        return signals.periodic(rec.q[i0:end], rec.tau[i0:end], dt, period, cutoff)
    except signals.SignalError as exc:
        raise IdentifyError(f"{rec.folder}: {exc}") from None


def identify_recordings(recordings: list[Recording], options: Options = Options()) -> Result:
    if not recordings:
        raise IdentifyError("no run folder given")
    first = recordings[0]
    nominal = PlanarArm.from_config(first.cfg)
    base = BaseSet.of(nominal, first.cfg.plant.coulomb_velocity)
    for rec in recordings[1:]:
        arm = PlanarArm.from_config(rec.cfg)
        if not (np.array_equal(arm.lengths, nominal.lengths) and rec.dt == first.dt):
            raise IdentifyError(f"{rec.folder}: another arm or rate than {first.folder} (link lengths, "
                                "timing.rate_hz): identify runs of one rig together")
    data = [derive(rec, options) for rec in recordings]
    try:
        fit = weighted_least_squares(base, data, ratios=options.ratios)
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise IdentifyError(f"the recordings cannot be fitted: {exc}") from None
    if not np.isfinite(fit.estimate).all() or fit.condition > 1e10:
        raise IdentifyError(f"the recordings do not excite every base parameter (condition number "
                            f"{fit.condition:.3g}): excite the joints with rig excite")
    return Result(base, nominal, fit, make_consistent(base, fit.estimate, fit.cov, nominal), recordings, data,
                  options)


def identify(folders: list[str | Path], options: Options = Options()) -> Result:
    return identify_recordings([load(f) for f in folders], options)


@dataclass(frozen=True)
class Validation:
    folder: Path
    t: np.ndarray
    measured: np.ndarray  # (N, n) commanded torque, through the same derivative filter
    predicted: np.ndarray  # (N, n)
    rms_error: np.ndarray  # (n,) N·m
    rms_torque: np.ndarray  # (n,) N·m

    @property
    def relative(self) -> np.ndarray:
        return self.rms_error / self.rms_torque


def validate(result: Result, folder: str | Path) -> Validation:
    rec = load(folder)
    d = derive(rec, result.options)
    predicted = result.predict(d)
    t = np.arange(d.target.shape[0]) * rec.dt
    err = predicted - d.target
    return Validation(rec.folder, t, d.target, predicted, np.sqrt(np.mean(err ** 2, axis=0)),
                      np.sqrt(np.mean(d.target ** 2, axis=0)))
