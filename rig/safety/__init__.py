"""The safety layer: a per-cycle supervisor with a named check per hazard, and the safe stop on every path."""

from .supervisor import Supervisor
from .trip import CHECKS, SafetyTrip, Trip

__all__ = ["CHECKS", "SafetyTrip", "Supervisor", "Trip"]
