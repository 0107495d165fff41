"""Velocity (and acceleration) from sampled, quantised joint angles: causal, one sample per cycle."""

from .base import EstimationError, Estimator, VelocityEstimator
from .difference import BackwardDifference
from .factory import make_estimator
from .levant import LevantDifferentiator
from .lowpass import ButterworthDifference
from .observer import ModelObserver, RuleModel
from .polyfit import SavitzkyGolay
from .tracking import TrackingObserver, tracking_gains

__all__ = [
    "BackwardDifference",
    "ButterworthDifference",
    "EstimationError",
    "Estimator",
    "LevantDifferentiator",
    "ModelObserver",
    "RuleModel",
    "SavitzkyGolay",
    "TrackingObserver",
    "VelocityEstimator",
    "make_estimator",
    "tracking_gains",
]
