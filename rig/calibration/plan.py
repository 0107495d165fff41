"""A load plan: the known wrenches of a calibration, read from YAML and checked before anything is measured.

A step is either an explicit wrench or a mass hung so that gravity pulls along `direction` (in the sensor
frame of eqs. (15)-(26)) through the point `at`: the force is m g u and the moment r x (m g u). Steps are
numbered from 1 in every message; step 0 is the tare (no load).

    name: uarm-basic
    capture: {tare_samples: 1000, samples: 200, steady_window: 100, steady_threshold: 0.05,
              settle_timeout_s: 10.0}
    steps:
      - {mass: 0.5, direction: +X, at_mm: [0, 40, 0]}
      - {wrench: [0, 0, 0, 0, 0, 0.1]}
      - {mass: 0.75, direction: -Z, at: [0.03, 0.0, 0.0], validation: true}
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from rig.config.base import as_tuples
from rig.yamlfile import format_validation_error, read_yaml

from .errors import PlanError

G = 9.80665  # m/s^2, standard gravity
Metre = Annotated[float, Field(ge=-10.0, le=10.0)]  # a load's point: a sensor's fixture is not 10 m long
Millimetre = Annotated[float, Field(ge=-10_000.0, le=10_000.0)]
AXIS_NAMES = {"X": 0, "Y": 1, "Z": 2}


class _Strict(BaseModel):
    """Strict as the rig config: no coercion, no NaN or infinity, unknown keys refused (rig.config.base)."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


class CaptureSettings(_Strict):
    """How long to listen: the tare, each step, and when a reading counts as steady."""

    tare_samples: int = Field(1000, ge=10, le=1_000_000, description="samples averaged for the tare")
    samples: int = Field(200, ge=10, le=1_000_000, description="samples captured per step")
    steady_window: int = Field(
        100, ge=4, le=1_000_000, description="samples in the window that must be steady"
    )
    steady_threshold: float = Field(
        0.05, gt=0, description="N: per channel, the window's std and the change of its halves' means"
    )
    settle_timeout_s: float = Field(
        10.0, gt=0, le=3600.0, description="s of rig time to wait for a steady reading"
    )
    adc_margin: int = Field(
        64, ge=0, le=1 << 15, description="counts: a sample this close to an ADC limit is rejected"
    )


class StepSpec(_Strict):
    label: str | None = None
    mass: float | None = Field(None, gt=0, le=1000.0, description="kg")
    direction: str | tuple[float, float, float] | None = None
    at: tuple[Metre, Metre, Metre] | None = Field(None, description="m, a point of the load's line of action")
    at_mm: tuple[Millimetre, Millimetre, Millimetre] | None = Field(
        None, description="the same point in mm"
    )
    wrench: tuple[float, float, float, float, float, float] | None = Field(
        None, description="[Fx, Fy, Fz, Mx, My, Mz] in N and N·m, sensor frame"
    )
    validation: bool = False

    @model_validator(mode="after")
    def _one_kind(self) -> StepSpec:
        hung = self.mass is not None or self.direction is not None
        if self.wrench is not None and (hung or self.at is not None or self.at_mm is not None):
            raise ValueError("give either wrench, or mass and direction (with at or at_mm), not both")
        if self.wrench is None and (self.mass is None or self.direction is None):
            raise ValueError("a step needs wrench, or both mass and direction")
        if self.at is not None and self.at_mm is not None:
            raise ValueError("give at (m) or at_mm (mm), not both")
        return self


class PlanSpec(_Strict):
    name: str = Field(min_length=1)
    description: str | None = None
    capture: CaptureSettings = CaptureSettings()
    steps: tuple[StepSpec, ...] = Field(min_length=1)


@dataclass(frozen=True)
class Step:
    number: int  # from 1; 0 is the tare
    wrench: np.ndarray  # (6,) N and N·m, sensor frame
    validation: bool
    text: str  # what the operator is asked to do

    @property
    def name(self) -> str:
        return f"step {self.number} ({self.text})"


@dataclass(frozen=True)
class LoadPlan:
    name: str
    capture: CaptureSettings
    steps: tuple[Step, ...]
    source: str

    @property
    def fit_steps(self) -> tuple[Step, ...]:
        return tuple(s for s in self.steps if not s.validation)

    @property
    def validation_steps(self) -> tuple[Step, ...]:
        return tuple(s for s in self.steps if s.validation)

    def with_capture(self, **changes: Any) -> LoadPlan:
        """The plan with some capture settings replaced (command-line overrides), validated again."""
        merged = self.capture.model_dump() | {k: v for k, v in changes.items() if v is not None}
        try:
            capture = CaptureSettings.model_validate(merged)
        except ValidationError as exc:
            raise PlanError(_plan_error(self.source, exc)) from None
        return LoadPlan(self.name, capture, self.steps, self.source)


def parse_direction(direction: str | tuple[float, float, float]) -> np.ndarray:
    """'+X', '-z', 'Y' or a 3-vector -> a unit vector in the sensor frame."""
    if isinstance(direction, str):
        d = direction.strip().upper()
        sign = -1.0 if d.startswith("-") else 1.0
        axis = d.lstrip("+-")
        if axis not in AXIS_NAMES or len(d) - len(axis) > 1:
            raise ValueError(f"direction {direction!r}: expected +X, -X, +Y, -Y, +Z, -Z or a 3-vector")
        u = np.zeros(3)
        u[AXIS_NAMES[axis]] = sign
        return u
    u = np.asarray(direction, dtype=float)
    norm = float(np.linalg.norm(u))
    if not np.isfinite(norm) or norm == 0.0:
        raise ValueError(f"direction {list(direction)}: a zero or non-finite vector has no direction")
    return u / norm


def hung_mass_wrench(mass: float, direction: np.ndarray, at: np.ndarray) -> np.ndarray:
    """[f, r x f] of a mass whose weight m g pulls along `direction` through the point `at` (m)."""
    f = mass * G * np.asarray(direction, dtype=float)
    return np.concatenate((f, np.cross(np.asarray(at, dtype=float), f)))


def _describe(spec: StepSpec, at: np.ndarray) -> str:
    if spec.wrench is not None:
        return "apply wrench [" + ", ".join(f"{v:g}" for v in spec.wrench) + "] (N, N·m)"
    d = spec.direction
    where = ", ".join(f"{1000 * v:g}" for v in at)
    pull = d.upper() if isinstance(d, str) else "(" + ", ".join(f"{v:g}" for v in d) + ")"
    return f"hang {spec.mass:g} kg pulling {pull} at ({where}) mm"


def _step(number: int, spec: StepSpec) -> Step:
    if spec.wrench is not None:
        wrench, at = np.array(spec.wrench, dtype=float), np.zeros(3)
    else:
        at = np.array(spec.at if spec.at is not None else spec.at_mm or (0.0, 0.0, 0.0), dtype=float)
        if spec.at_mm is not None:
            at = at / 1000.0
        try:
            u = parse_direction(spec.direction)  # type: ignore[arg-type]
        except ValueError as exc:
            raise PlanError(f"step {number}: {exc}") from None
        wrench = hung_mass_wrench(spec.mass, u, at)  # type: ignore[arg-type]
    text = spec.label or _describe(spec, at)
    wrench.setflags(write=False)
    return Step(number, wrench, spec.validation, text)


def _plan_error(source: str, exc: ValidationError) -> str:
    """Pydantic's errors with key paths, steps numbered from 1 as everywhere else."""

    def steps_from_one(loc: list[str]) -> list[str]:
        if len(loc) >= 2 and loc[0] == "steps" and loc[1].isdigit():
            return [f"step {int(loc[1]) + 1}"] + loc[2:]
        return loc

    return format_validation_error(source, exc, "invalid load plan", steps_from_one)


def plan_from_dict(data: Any, source: str = "<plan>") -> LoadPlan:
    if not isinstance(data, dict):
        raise PlanError(f"{source}: expected a mapping with name and steps, got {type(data).__name__}")
    try:
        spec = PlanSpec.model_validate(as_tuples(data))
    except ValidationError as exc:
        raise PlanError(_plan_error(source, exc)) from None
    steps = tuple(_step(i, s) for i, s in enumerate(spec.steps, start=1))
    return LoadPlan(spec.name, spec.capture, steps, source)


def load_plan(path: str | Path) -> LoadPlan:
    """Read and validate a load plan YAML (its loads are checked against a sensor by `checks`)."""
    return plan_from_dict(read_yaml(path, "load plan", PlanError), str(path))
