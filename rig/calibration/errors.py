"""What `rig calibrate` refuses, each naming what was wrong and where (step number, axis, file)."""

from __future__ import annotations

from rig.errors import RigError


class CalibrateError(RigError):
    """Base of every refusal of the calibration tool; the CLI prints it as one line."""


class PlanError(CalibrateError):
    """A load plan that cannot be read or used: the message names the file, the step and the key."""


class RankDeficientPlan(PlanError):
    """The plan's loads do not determine the 6x6 matrix: some wrench direction is never varied."""


class LoadOutOfRange(PlanError):
    """A step asks for more than the sensor can read (Table 1 axis range or one channel's range)."""


class RecordingError(CalibrateError):
    """A recording that cannot be read, or that does not match the plan (the message names the step)."""


class NotSteady(CalibrateError):
    """The signal moves more than the steadiness threshold allows (tare, or a step after its timeout)."""


class FitError(CalibrateError):
    """A fit that must not be written as if it were good: singular, ill-conditioned, or starved of samples."""
