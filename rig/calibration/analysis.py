"""From a recording to a calibration and its figures: reject bad samples, fit, validate, compare with nominal.

The channels are converted exactly as the DAQ device will convert them (ChannelScale, then
sensor.zero_offsets), so the matrix fitted here acts on the quantity the driver feeds it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rig.config.sensor import SensorConfig
from rig.sensor.channels import ChannelScale
from rig.sensor.equations import nominal_matrix

from .checks import check_design, check_ranges, full_scale
from .errors import FitError, NotSteady
from .fit import Fit, NominalComparison, apply, compare_nominal, fit_calibration
from .plan import CaptureSettings, LoadPlan
from .quality import AxisFigures, Validation, held_out, k_fold, residual_figures
from .recording import Recording, StepData, check_against
from .steady import steadiness


def counts_to_forces(sensor: SensorConfig, counts: np.ndarray) -> np.ndarray:
    """Raw counts (n, 6) -> differential forces in N, as rig.devices.daq does for one sample."""
    return ChannelScale.from_config(sensor).to_force(counts) - np.asarray(sensor.zero_offsets, dtype=float)


def near_limits(sensor: SensorConfig, data: StepData, margin: int) -> np.ndarray:
    """(m,) True for a sample with a channel flagged, or within `margin` counts of an ADC limit."""
    scale = ChannelScale.from_config(sensor)
    c = data.counts
    near = (c <= scale.min_count + margin) | (c >= scale.max_count - margin)
    return (near | data.saturated).any(axis=1)


@dataclass(frozen=True)
class Tare:
    mean: np.ndarray  # (6,) N, per channel
    std: np.ndarray  # (6,) N
    samples: int


def tare_figures(sensor: SensorConfig, data: StepData, threshold: float) -> Tare:
    """Mean and std per channel of the unloaded sensor; refused if it is not steady."""
    f = counts_to_forces(sensor, data.counts)
    steady = steadiness(f, threshold)
    if not steady.ok:
        raise NotSteady(f"tare: the unloaded sensor is not steady: {steady.worst()} "
                        "(capture.steady_threshold); check for vibration, a touching cable or warm-up drift")
    return Tare(f.mean(axis=0), steady.std, len(f))


@dataclass(frozen=True)
class Samples:
    wrenches: np.ndarray  # (n, 6) the known load of each sample
    forces: np.ndarray  # (n, 6) N
    steps: np.ndarray  # (n,) step number
    validation: np.ndarray  # (n,) bool


@dataclass(frozen=True)
class Result:
    fit: Fit
    fit_figures: AxisFigures
    fit_residuals: np.ndarray
    samples: Samples
    validation: Validation
    nominal: np.ndarray
    comparison: NominalComparison
    tare: Tare
    rejected: dict[int, int]  # step -> samples rejected near the ADC limits
    fs: np.ndarray


def assemble(plan: LoadPlan, sensor: SensorConfig, rec: Recording, settings: CaptureSettings
             ) -> tuple[Samples, dict[int, int]]:
    """One row per usable sample; samples near the ADC limits are dropped and counted per step."""
    loads = {0: (np.zeros(6), False)} | {s.number: (s.wrench, s.validation) for s in plan.steps}
    rows_w, rows_f, rows_s, rows_v, rejected = [], [], [], [], {}
    for number in sorted(loads):
        data = rec.steps[number]
        bad = near_limits(sensor, data, settings.adc_margin)
        if bad.any():
            rejected[number] = int(bad.sum())
        keep = ~bad
        if not keep.any():
            where = "the tare" if number == 0 else plan.steps[number - 1].name
            raise FitError(f"{rec.source}: {where}: all {len(bad)} samples are at or near the ADC limits; "
                           "the load overdrives a channel")
        m = int(keep.sum())
        w, val = loads[number]
        rows_w.append(np.tile(w, (m, 1)))
        rows_f.append(counts_to_forces(sensor, data.counts[keep]))
        rows_s.append(np.full(m, number))
        rows_v.append(np.full(m, val))
    samples = Samples(np.vstack(rows_w), np.vstack(rows_f), np.concatenate(rows_s), np.concatenate(rows_v))
    return samples, rejected


def analyse(plan: LoadPlan, sensor: SensorConfig, rec: Recording, *, k: int = 5) -> Result:
    """Check, fit and judge; raises FitError rather than return a calibration unfit to use."""
    check_ranges(plan, sensor)
    check_design(plan, sensor)
    check_against(rec, plan)
    tare = tare_figures(sensor, rec.steps[0], plan.capture.steady_threshold)
    fs = full_scale(sensor)
    samples, rejected = assemble(plan, sensor, rec, plan.capture)
    train = ~samples.validation
    fit = fit_calibration(samples.wrenches[train], samples.forces[train], fs, sensor.cell_range)
    residuals = apply(fit.matrix, fit.bias, samples.forces[train]) - samples.wrenches[train]
    figures = residual_figures(residuals, fs, 7)
    if samples.validation.any():
        v = samples.validation
        validation = held_out(fit.matrix, fit.bias, samples.wrenches[v], samples.forces[v],
                              samples.steps[v], fs)
    else:
        validation = k_fold(samples.wrenches, samples.forces, samples.steps, fs, sensor.cell_range, k)
    nominal = nominal_matrix(sensor.d1, sensor.d2)
    return Result(fit, figures, residuals, samples, validation, nominal,
                  compare_nominal(fit, nominal, fs, sensor.cell_range),
                  tare, rejected, fs)
