"""Build the configured estimator: `estimation:` picks the method; the rig gives rate and resolution."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from rig import kernel
from rig.config import ConfigError, RigConfig
from rig.config.estimation import EstimationConfig
from rig.devices.encoder import EncoderScale

from .base import EstimationError, Estimator
from .compiled import CompiledModelObserver, CompiledSavitzkyGolay, compiles
from .difference import BackwardDifference
from .levant import LevantDifferentiator
from .lowpass import ButterworthDifference
from .observer import AccelerationModel, ModelObserver, RuleModel
from .polyfit import SavitzkyGolay
from .tracking import TrackingObserver


def rule_model(cfg: RigConfig) -> RuleModel:
    """The observer's model: eq. (6) on cfg's rule with the NOMINAL arm (Table 2), as the controller's."""
    from rig.model.constraint import LineConstraint
    from rig.model.dynamics import PlanarArm
    from rig.model.rule import RuleDynamics

    return RuleModel(RuleDynamics(PlanarArm.from_config(cfg), LineConstraint.from_config(cfg)))


def _free_model(cfg: RigConfig) -> AccelerationModel:
    """The observer's model in free space (task.constraint null): the nominal free arm, rig.model.free."""
    from rig.model.free import FreeModel

    return FreeModel.from_config(cfg)


def make_estimator(
    cfg: RigConfig | EstimationConfig,
    n: int | None = None,
    rate_hz: float | None = None,
    resolution: float | Sequence[float] | np.ndarray | None = None,
    model: AccelerationModel | None = None,
    *,
    core: str = "auto",
) -> Estimator | CompiledSavitzkyGolay | CompiledModelObserver:
    """The estimator `estimation.method` for n joints sampled at rate_hz.

    Given the whole RigConfig, n, the rate and the resolution come from it (joints, timing.rate_hz, each
    encoder's rad per count); given an EstimationConfig, n and rate_hz are required. `resolution` is rad
    per count (per joint or one for all): the rest logic's tolerance is rest_tolerance_counts of it. With
    no resolution a joint is at rest only while its angle is bit-for-bit unchanged, as integer counts give.
    `model` is the observer's q̈(q, q̇, τ); by default the rule's eq. (6) of the RigConfig (an
    EstimationConfig alone has no model: the observer then needs `model`).

    core (rig.kernel.module): "auto" runs Savitzky-Golay and the observer compiled when the kernel is
    built (the observer only on the rule's eq. (6) as its model, the default; a model of the caller's runs
    in Python; the other methods are Python only), "python" the reference, "compiled" the kernel (an error
    for what it cannot run).
    """
    ckernel = kernel.module(core)
    if isinstance(cfg, RigConfig):
        est = cfg.estimation
        n = cfg.n_joints if n is None else n
        rate_hz = cfg.timing.rate_hz if rate_hz is None else rate_hz
        if resolution is None:
            resolution = [EncoderScale.from_config(j.encoder).rad_per_count for j in cfg.joints]
    else:
        est = cfg
        if n is None or rate_hz is None:
            raise TypeError("make_estimator(EstimationConfig, n, rate_hz): n and rate_hz are required")
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ConfigError(f"timing.rate_hz: the estimator needs a positive rate, got {rate_hz!r}")
    period = 1.0 / rate_hz
    tol = 0.0 if resolution is None else est.rest_tolerance_counts * np.asarray(resolution, dtype=float)
    common = {
        "rest_window": est.rest_window_s,
        "rest_tolerance": tol,
        "max_gap": est.max_gap_periods * period,
    }
    try:
        if est.method == "backward":
            return BackwardDifference(n, period, **common)
        if est.method == "butterworth":
            b = est.butterworth
            return ButterworthDifference(n, period, b.cutoff_hz, b.order, **common)
        if est.method == "savgol":
            s = est.savgol
            sg = SavitzkyGolay(n, period, s.samples(rate_hz), s.polyorder, **common)
            return CompiledSavitzkyGolay(sg, ckernel) if ckernel is not None else sg
        if core == "compiled" and est.method != "observer":
            raise ValueError(
                f"estimation.method: the compiled kernel has savgol and observer only, not {est.method!r}"
            )
        if est.method == "tracking":
            k = est.tracking
            return TrackingObserver(n, period, k.bandwidth_hz, k.order, **common)
        if est.method == "observer":
            if model is None:
                if not isinstance(cfg, RigConfig):
                    raise ConfigError(
                        "estimation.observer: the observer needs the rig's model: give the whole config "
                        "(or a model)"
                    )
                model = rule_model(cfg) if cfg.task.constraint is not None else _free_model(cfg)
            obs = ModelObserver(n, period, est.observer.bandwidth_hz, model, **common)
            if ckernel is not None and compiles(obs):
                return CompiledModelObserver(obs, ckernel)
            if core == "compiled":
                raise ValueError("estimation.observer: the compiled kernel runs the rule's eq. (6) on 3 "
                                 "joints as the model only, not the model given")
            return obs
        if est.method == "levant":
            lv = est.levant
            return LevantDifferentiator(n, period, lv.lipschitz, lv.lambda0, lv.lambda1, **common)
    except EstimationError as exc:
        raise ConfigError(f"estimation.{est.method}: {exc} (at timing.rate_hz = {rate_hz:g})") from None
    # Unreachable while the schema's Literal lists exactly these methods.
    raise ConfigError(f"estimation.method: unknown method {est.method!r}")
